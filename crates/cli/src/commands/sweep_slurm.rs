//! `washboard sweep --emit slurm DIR`: a job-array script with one task per
//! run directory, each task calling `washboard sweep task RUN_DIR` (the
//! same skip, redo and log logic as a local sweep).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use super::sweep_spec::{Plan, describe};

/// The script's name inside the sweep directory.
pub const SCRIPT: &str = "sweep.sbatch";

/// A word for a POSIX shell, single-quoted.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `#SBATCH` lines are read by sbatch, not by a shell: a path with
/// whitespace would be cut there.
fn sbatch_path(p: &Path) -> anyhow::Result<String> {
    let s = p.display().to_string();
    if s.chars().any(|c| c.is_whitespace() || c == '%') {
        bail!(
            "{s}: a Slurm output path cannot hold whitespace or `%`; emit into another directory"
        );
    }
    Ok(s)
}

/// The script text for `runs` (absolute run directories), in task order.
pub fn script_text(
    plan: &Plan,
    dir: &Path,
    runs: &[PathBuf],
    exe: &Path,
) -> anyhow::Result<String> {
    let o = &plan.slurm;
    let last = runs.len().checked_sub(1).context("the sweep has no runs")?;
    let mut array = format!("0-{last}");
    if let Some(n) = o.max_parallel {
        array.push_str(&format!("%{n}"));
    }
    let slurm_out = dir.join("slurm");
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!("#SBATCH --job-name={}\n", o.job_name));
    s.push_str(&format!("#SBATCH --array={array}\n"));
    s.push_str(&format!("#SBATCH --time={}\n", o.time));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", o.cpus_per_task));
    if let Some(m) = &o.mem {
        s.push_str(&format!("#SBATCH --mem={m}\n"));
    }
    if let Some(p) = &o.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(a) = &o.account {
        s.push_str(&format!("#SBATCH --account={a}\n"));
    }
    for e in &o.extra {
        s.push_str(&format!("#SBATCH {e}\n"));
    }
    // Slurm's own output per task; the run's output is in its log.txt.
    s.push_str(&format!(
        "#SBATCH --output={}/%A_%a.out\n",
        sbatch_path(&slurm_out)?
    ));
    s.push_str(&format!(
        "#\n# Made by `washboard sweep --emit slurm` from {}: {} runs of {},\n",
        plan.spec_path.display(),
        runs.len(),
        plan.scene_path.display()
    ));
    s.push_str(&format!(
        "# one array task each. Submit: sbatch {}\n# When done: washboard sweep collect {}\n",
        dir.join(SCRIPT).display(),
        dir.display()
    ));
    s.push_str(
        "# A task skips a complete session and redoes a half-written one, so\n# resubmitting the script (or some tasks: sbatch --array=3,7 ...) resumes.\nset -euo pipefail\n\n",
    );
    s.push_str(&format!(
        "WASHBOARD={}\n",
        shell_quote(&exe.display().to_string())
    ));
    s.push_str("RUNS=(\n");
    for (i, (run, planned)) in runs.iter().zip(&plan.runs).enumerate() {
        s.push_str(&format!(
            "  {}  # {i}: {}\n",
            shell_quote(&run.display().to_string()),
            describe(&planned.parameters).replace('\n', " ")
        ));
    }
    s.push_str(")\n\n");
    s.push_str("RUN=${RUNS[$SLURM_ARRAY_TASK_ID]}\n");
    s.push_str("echo \"task $SLURM_ARRAY_TASK_ID on $(hostname): $RUN\"\n");
    s.push_str("exec \"$WASHBOARD\" sweep task \"$RUN\"\n");
    Ok(s)
}

/// Writes DIR/sweep.sbatch (executable) and DIR/slurm/ for Slurm's output.
pub fn write_script(
    plan: &Plan,
    dir: &Path,
    runs: &[PathBuf],
    exe: &Path,
) -> anyhow::Result<PathBuf> {
    let dir = std::path::absolute(dir)?;
    let runs: Vec<PathBuf> = runs
        .iter()
        .map(std::path::absolute)
        .collect::<std::io::Result<_>>()?;
    let text = script_text(plan, &dir, &runs, exe)?;
    let slurm_out = dir.join("slurm");
    std::fs::create_dir_all(&slurm_out)
        .with_context(|| format!("creating {}", slurm_out.display()))?;
    let path = dir.join(SCRIPT);
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("making {} executable", path.display()))?;
    }
    Ok(path)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_script_has_one_task_per_run_with_its_own_paths_and_the_specs_resources() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(
            tmp.path().join("scene.toml"),
            "kind = \"dem\"\nname = \"t\"\n[dem]\nperiodic_length_m = 0.16\nduration_s = 0.01\n",
        )
        .unwrap();
        let spec = tmp.path().join("spec.toml");
        std::fs::write(
            &spec,
            "scene = \"scene.toml\"\nseeds = [1, 2, 3]\n[grid]\ndem.restitution = [0.5, 0.9]\n[slurm]\ntime = \"00:10:00\"\ncpus_per_task = 2\nmem = \"2G\"\npartition = \"short\"\nmax_parallel = 4\nextra = [\"--qos=low\"]\n",
        )
        .unwrap();
        let plan = Plan::load(&spec).unwrap();
        let dir = tmp.path().join("out");
        let runs: Vec<PathBuf> = plan
            .runs
            .iter()
            .map(|r| dir.join("runs").join(&r.name))
            .collect();
        let text = script_text(&plan, &dir, &runs, Path::new("/opt/wb's/washboard")).unwrap();
        for line in [
            "#SBATCH --array=0-5%4\n",
            "#SBATCH --time=00:10:00\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --mem=2G\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --qos=low\n",
            "WASHBOARD='/opt/wb'\\''s/washboard'\n",
            "exec \"$WASHBOARD\" sweep task \"$RUN\"\n",
        ] {
            assert!(text.contains(line), "{line:?} missing from\n{text}");
        }
        assert!(text.contains(&format!(
            "#SBATCH --output={}/slurm/%A_%a.out\n",
            dir.display()
        )));
        // Task i runs the i-th run directory, each once.
        let listed: Vec<&str> = text
            .lines()
            .skip_while(|l| *l != "RUNS=(")
            .skip(1)
            .take_while(|l| *l != ")")
            .collect();
        assert_eq!(listed.len(), 6);
        for (i, (line, run)) in listed.iter().zip(&runs).enumerate() {
            assert!(
                line.starts_with(&format!("  '{}'  # {i}: ", run.display())),
                "{line}"
            );
        }
        assert!(
            listed[5].ends_with("dem.restitution = 0.9, dem.seed = 3"),
            "{}",
            listed[5]
        );
        // The script is valid shell.
        let path = tmp.path().join("s.sh");
        std::fs::write(&path, &text).unwrap();
        let check = std::process::Command::new("bash")
            .arg("-n")
            .arg(&path)
            .status()
            .unwrap();
        assert!(check.success());
        // Without a [slurm] section: the documented defaults.
        std::fs::write(&spec, "scene = \"scene.toml\"\nseeds = [1]\n").unwrap();
        let plan = Plan::load(&spec).unwrap();
        let text = script_text(&plan, &dir, &runs[..1], Path::new("/wb")).unwrap();
        assert!(
            text.contains("#SBATCH --array=0-0\n#SBATCH --time=01:00:00\n"),
            "{text}"
        );
        assert!(!text.contains("--mem") && !text.contains("--partition"));
    }
}
