//! `paquad` command-line binary: a thin shell over [`paquad::cli`].
//!
//! Exit codes: 0 success, 1 numerical or internal failure, 2 bad input (a file, field, value
//! or path named in the message), 130 interrupted.

use clap::Parser;

fn main() {
    let cli = paquad::cli::Cli::parse();
    let code = match run(cli) {
        Ok(()) => 0,
        Err(err) => {
            let code = err
                .downcast_ref::<paquad::cli::CliError>()
                .map(|e| e.exit_code())
                .unwrap_or(1);
            // One line: the message chain joined by ": ".
            let msg = err.chain().map(|c| c.to_string()).collect::<Vec<_>>().join(": ");
            eprintln!("paquad: {}", msg.replace('\n', " "));
            code
        }
    };
    std::process::exit(code);
}

fn run(cli: paquad::cli::Cli) -> anyhow::Result<()> {
    paquad::cli::dispatch(cli)?;
    Ok(())
}
