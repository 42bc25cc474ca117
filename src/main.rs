//! `paquad` command-line binary: the clap front end (`cli/`, one file per command) over the
//! `paquad` library.
//!
//! Exit codes: 0 success, 1 numerical or internal failure, 2 bad input (a file, field, value
//! or path named in the message), 130 interrupted.

use clap::Parser;

mod cli;

fn main() {
    // Like other Unix filters, end quietly when the reader of stdout goes away
    // (`paquad ik ... | head`), instead of panicking on the failed write.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = cli::Cli::parse();
    let code = match run(cli) {
        Ok(()) => 0,
        Err(err) => {
            let code = err.downcast_ref::<cli::CliError>().map(|e| e.exit_code()).unwrap_or(1);
            // One line: the message chain joined by ": ".
            let msg = err.chain().map(|c| c.to_string()).collect::<Vec<_>>().join(": ");
            eprintln!("paquad: {}", msg.replace('\n', " "));
            code
        }
    };
    std::process::exit(code);
}

fn run(cli: cli::Cli) -> anyhow::Result<()> {
    // PAQUAD_SIMD=baseline: the hot kernels' baseline copies (paquad::modal::simd).
    paquad::modal::simd::from_env_value(std::env::var_os("PAQUAD_SIMD").as_deref()).map_err(cli::CliError::input)?;
    cli::dispatch(cli)?;
    Ok(())
}
