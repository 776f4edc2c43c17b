//! `mwd-calib`: see `mwd-calib --help`.

fn main() -> std::process::ExitCode {
    mwd_calib::cli::main()
}
