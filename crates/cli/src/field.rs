//! `magswarm field` (being written, issue 2).

/// Arguments of `magswarm field`.
#[derive(Debug, clap::Args)]
pub struct FieldArgs {}

/// Runs `magswarm field`; returns the exit code.
pub fn run(_args: &FieldArgs) -> anyhow::Result<u8> {
    anyhow::bail!("not yet written")
}
