//! `mwd-calib`: see `mwd-calib --help`.

fn main() -> std::process::ExitCode {
    mwd_calib_cli::cli::main()
}
