//! `powder sweep SWEEP --emit slurm`: an sbatch job array, one task per
//! point (`powder sweep SWEEP --point $SLURM_ARRAY_TASK_ID`), and a final
//! job, after the whole array, that runs the sweep once more: every point
//! is complete by then, so it only gathers the points and summary tables.
//! The dataset is the one a local sweep writes.

use super::Args;
use super::spec::Sweep;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Writes `slurm/array.sbatch`, `slurm/finish.sbatch` and `slurm/submit.sh`
/// under the sweep's root; returns their paths.
pub fn emit(root: &Path, sweep: &Sweep, a: &Args) -> Result<Vec<PathBuf>> {
    let dir = root.join("slurm");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let exe = std::env::current_exe().context("cannot find the powder binary")?;
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let sweep_file = abs(&a.sweep);
    std::fs::create_dir_all(root).ok();
    let out = abs(root);
    let mut head = String::from("#!/bin/bash\n");
    if let Some(p) = &a.partition {
        head.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &a.time {
        head.push_str(&format!("#SBATCH --time={t}\n"));
    }
    head.push_str(&format!("#SBATCH --cpus-per-task={}\n", a.cpus_per_task));
    let q = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', "'\\''"));
    let array = format!(
        "{head}#SBATCH --job-name=powder-{name}\n#SBATCH --array=0-{last}\n#SBATCH --output={log}/point-%a.log\nexec {exe} sweep {sweep} --out {out} --point \"$SLURM_ARRAY_TASK_ID\" --jobs 1 --progress plain\n",
        name = sweep.name,
        last = sweep.points.len().saturating_sub(1),
        log = q(&out.join("slurm")),
        exe = q(&exe),
        sweep = q(&sweep_file),
        out = q(&out),
    );
    let finish = format!(
        "{head}#SBATCH --job-name=powder-{name}-gather\n#SBATCH --output={log}/gather.log\nexec {exe} sweep {sweep} --out {out} --jobs {cpus} --progress plain\n",
        name = sweep.name,
        log = q(&out.join("slurm")),
        exe = q(&exe),
        sweep = q(&sweep_file),
        out = q(&out),
        cpus = a.cpus_per_task,
    );
    let submit = format!(
        "#!/bin/bash\n# Submits the array and, after it (whatever its tasks' exit), the gathering job.\nset -euo pipefail\ncd {dir}\narray=$(sbatch --parsable array.sbatch)\nsbatch --parsable --dependency=afterany:\"${{array%%;*}}\" finish.sbatch\n",
        dir = q(&out.join("slurm")),
    );
    let mut written = Vec::new();
    for (name, text) in [
        ("array.sbatch", array),
        ("finish.sbatch", finish),
        ("submit.sh", submit),
    ] {
        let path = dir.join(name);
        // Written whole or not at all: a full disk must not leave a cut
        // script that sbatch would take.
        crate::store::write_bytes(&path, text.as_bytes(), true)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).ok();
        }
        written.push(path);
    }
    Ok(written)
}
