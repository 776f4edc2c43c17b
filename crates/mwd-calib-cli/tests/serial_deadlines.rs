//! Every wait on the serial port ends at its deadline, and bad link settings are
//! refused before the port is touched.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::tool;
use serialport::SerialPort;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// `probe info` on a port another process also reads: the thief takes the bytes
/// between our poll and our read. With a blocking read after poll this waited for
/// ever; the answer must come (as an error) within the timeout and attempts.
#[test]
fn a_port_shared_with_another_reader_still_times_out() {
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    // The thief: reads the same device all the time.
    let mut thief = std::fs::OpenOptions::new().read(true).open(&path).unwrap();
    std::thread::spawn(move || {
        let mut b = [0u8; 64];
        while thief.read(&mut b).is_ok() {}
    });
    // The "probe": one burst of bytes (no valid frame) soon after the request,
    // then silence for good.
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(50));
        let _ = master.write_all(&[0x55; 8]);
        std::thread::sleep(Duration::from_secs(60));
    });
    let start = Instant::now();
    tool()
        .args([
            "probe",
            "--port",
            &path,
            "--timeout-ms",
            "300",
            "--attempts",
            "2",
            "info",
        ])
        .timeout(Duration::from_secs(20))
        .assert()
        .failure()
        .code(1)
        .stderr(predicates::str::contains("did not answer"));
    // 2 attempts × 300 ms plus start-up; far below the 20 s kill.
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{:?}",
        start.elapsed()
    );
    drop(slave);
}

#[test]
fn zero_attempts_zero_timeout_and_bad_baud_are_refused() {
    let (_master, slave) = serialport::TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    for (args, says) in [
        (vec!["--attempts", "0"], "--attempts 0"),
        (vec!["--timeout-ms", "0"], "--timeout-ms 0"),
        (vec!["--baud", "0"], "--baud 0: not a supported baud rate"),
        (
            vec!["--baud", "123"],
            "--baud 123: not a supported baud rate",
        ),
    ] {
        tool()
            .args(["probe", "--port", &path])
            .args(&args)
            .arg("info")
            .timeout(Duration::from_secs(20))
            .assert()
            .failure()
            .code(1)
            .stderr(predicates::str::contains(says));
    }
}

#[test]
fn a_second_program_on_the_same_port_is_refused() {
    let (_master, slave) = serialport::TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    let _first = mwd_calib_cli::probe::serial::SerialPort::open(
        &path,
        115_200,
        Duration::from_millis(10),
        Duration::from_millis(100),
    )
    .unwrap();
    tool()
        .args(["probe", "--port", &path, "info"])
        .timeout(Duration::from_secs(20))
        .assert()
        .failure()
        .code(1)
        .stderr(predicates::str::contains("in use by another program"));
}
