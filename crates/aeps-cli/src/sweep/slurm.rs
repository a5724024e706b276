//! `--emit slurm`: the job-array script made from `deploy/slurm/aeps-sweep.sbatch`,
//! one task per variant and shard and a dependent merge job. Nothing runs here.

use super::{Manifest, Prepared, path_str};
use crate::run_folder::write_atomic;
use anyhow::{Context, Result, anyhow, bail};
use std::path::{Path, PathBuf};

/// The documented job-array script; [`slurm_script`] fills in its `#SBATCH` lines and
/// its configuration block.
pub const SLURM_TEMPLATE: &str = include_str!("../../../../deploy/slurm/aeps-sweep.sbatch");

/// First line of the configuration block of [`SLURM_TEMPLATE`].
pub const CONFIG_BEGIN: &str = "# >>> configuration";
/// Last line of the configuration block of [`SLURM_TEMPLATE`].
pub const CONFIG_END: &str = "# <<< configuration";

/// Scheduler settings of `--emit slurm`.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// The aeps-cli binary the jobs run (absolute; `AEPS_CLI` overrides it at submit time).
    pub cli: PathBuf,
    /// The folder the jobs run in (absolute): relative paths of the sweep are relative to it.
    pub workdir: PathBuf,
    /// Shards per variant.
    pub shards: u64,
    /// CPUs (worker threads) per array task.
    pub threads: usize,
}

/// Quote for bash: as is when plain, else in single quotes.
#[must_use]
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_./=+,:@%-".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The job-array script for a prepared sweep: [`SLURM_TEMPLATE`] with its `#SBATCH`
/// lines and configuration block filled in.
pub fn slurm_script(m: &Manifest, dir: &Path, s: &SlurmOptions) -> Result<String> {
    let tasks = (m.variants.len() as u64)
        .checked_mul(s.shards)
        .ok_or_else(|| anyhow!("too many tasks"))?;
    if tasks == 0 {
        bail!("a sweep without variants");
    }
    let abs_dir = if dir.is_absolute() {
        dir.to_path_buf()
    } else {
        s.workdir.join(dir)
    };
    let workdir = path_str(&s.workdir, "working folder")?;
    let abs = path_str(&abs_dir, "sweep folder")?;
    for (what, p) in [("working folder", &workdir), ("sweep folder", &abs)] {
        if p.chars()
            .any(|c| c.is_whitespace() || c == '%' || c == '\'' || c == '"')
        {
            bail!(
                "{what} {p} holds a space, quote or %: #SBATCH lines cannot name it; fix: use a folder without them"
            );
        }
    }
    let sbatch = [
        "#SBATCH --job-name=aeps-sweep".to_string(),
        format!("#SBATCH --array=0-{}", tasks - 1),
        format!("#SBATCH --cpus-per-task={}", s.threads),
        format!("#SBATCH --chdir={workdir}"),
        format!("#SBATCH --output={abs}/slurm/logs/%x-%A_%a.out"),
    ];
    let mut config = vec![
        CONFIG_BEGIN.to_string(),
        "# Written by `aeps-cli sweep --emit slurm`; see the comments above.".to_string(),
        format!(
            "AEPS_CLI=${{AEPS_CLI:-{}}}",
            sh_quote(&path_str(&s.cli, "aeps-cli path")?)
        ),
        format!("SWEEP_WORKDIR={}", sh_quote(&workdir)),
        format!("SWEEP_DIR={}", sh_quote(&path_str(dir, "sweep folder")?)),
        format!("TRIALS={}", m.trials),
        format!("SHARDS={}", s.shards),
        format!("THREADS={}", s.threads),
        format!(
            "RUN_ARGS=({})",
            m.run_args
                .iter()
                .map(|a| sh_quote(a))
                .collect::<Vec<_>>()
                .join(" ")
        ),
        "VARIANTS=(".to_string(),
    ];
    for v in &m.variants {
        config.push(format!("  {}", sh_quote(&v.label)));
    }
    config.push(")".to_string());
    config.push(CONFIG_END.to_string());
    let mut out = String::new();
    let (mut in_config, mut sbatch_done, mut config_done) = (false, false, false);
    for line in SLURM_TEMPLATE.lines() {
        if in_config {
            if line.trim_end() == CONFIG_END {
                in_config = false;
            }
            continue;
        }
        if line.starts_with("#SBATCH ") {
            if !sbatch_done {
                for l in &sbatch {
                    out.push_str(l);
                    out.push('\n');
                }
                sbatch_done = true;
            }
            continue;
        }
        if line.trim_end() == CONFIG_BEGIN {
            for l in &config {
                out.push_str(l);
                out.push('\n');
            }
            in_config = true;
            config_done = true;
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    if !(sbatch_done && config_done) || in_config {
        bail!(
            "deploy/slurm/aeps-sweep.sbatch lost its #SBATCH lines or configuration markers (a bug)"
        );
    }
    Ok(out)
}

/// Write `DIR/slurm/aeps-sweep.sbatch` (executable) and `DIR/slurm/logs/` for a
/// prepared sweep and return the script. Nothing runs.
pub fn emit_slurm(p: &Prepared, s: &SlurmOptions) -> Result<String> {
    if s.shards == 0 || s.shards > p.manifest.trials {
        bail!(
            "--shards {} must be within 1..={} (the trials): every shard needs a trial",
            s.shards,
            p.manifest.trials
        );
    }
    let script = slurm_script(&p.manifest, &p.dir, s)?;
    let logs = p.dir.join("slurm").join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let path = p.dir.join("slurm").join("aeps-sweep.sbatch");
    write_atomic(&path, script.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("cannot make {} executable", path.display()))?;
    }
    Ok(script)
}
