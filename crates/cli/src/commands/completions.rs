//! `washboard completions`: shell completion scripts.

use clap::CommandFactory;
use clap_complete::Shell;

/// Print a completion script for a shell, e.g.
/// `washboard completions bash > ~/.local/share/bash-completion/completions/washboard`
/// or `washboard completions zsh > ~/.zfunc/_washboard`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// bash, zsh, fish, elvish or powershell.
    shell: Shell,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut command = super::Cli::command();
    clap_complete::generate(
        args.shell,
        &mut command,
        "washboard",
        &mut std::io::stdout(),
    );
    Ok(())
}
