//! Shell completions and man pages, generated from the command's own clap definitions
//! (`slidecast completions SHELL`, `slidecast man [-o DIR]`), so they name every subcommand and
//! flag the binary takes.

use std::path::Path;

use clap_complete::Shell;

/// The completion script for `shell`, for the command `cmd` (named `slidecast`).
pub fn completions(cmd: &mut clap::Command, shell: Shell) -> Vec<u8> {
    let mut out = Vec::new();
    clap_complete::generate(shell, cmd, "slidecast", &mut out);
    out
}

/// The man pages of `cmd` and of each of its subcommands, as `(file name, roff)`:
/// `slidecast.1`, then `slidecast-bake.1` and so on (section 1), the main page first.
pub fn man_pages(cmd: clap::Command) -> std::io::Result<Vec<(String, Vec<u8>)>> {
    let mut cmd = cmd.disable_help_subcommand(true);
    cmd.build();
    let mut pages = Vec::new();
    let mut render = |c: clap::Command| -> std::io::Result<()> {
        let man = clap_mangen::Man::new(c);
        let mut roff = Vec::new();
        man.render(&mut roff)?;
        pages.push((man.get_filename(), roff));
        Ok(())
    };
    render(cmd.clone())?;
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        render(sub.clone())?;
    }
    Ok(pages)
}

/// Writes `pages` into `dir` (created if missing), each through a temporary file renamed into
/// place, all of them or none; returns the paths written.
pub fn write_pages(
    dir: &Path,
    pages: &[(String, Vec<u8>)],
) -> Result<Vec<std::path::PathBuf>, slidecast::export::ExportError> {
    let mut staging = slidecast::export::files::Staging::new();
    let mut written = Vec::new();
    for (name, roff) in pages {
        let path = dir.join(name);
        staging.stage(&path, roff)?;
        written.push(path);
    }
    staging.commit()?;
    Ok(written)
}
