//! The `caricature3d` command line.

mod cli;

fn main() -> std::process::ExitCode {
    caricature3d::util::sequential_linear_algebra();
    match cli::run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("caricature3d: error: {}", cli::one_line(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
