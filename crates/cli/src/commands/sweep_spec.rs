//! Sweep specifications: a scene plus parameter lists, expanded into runs,
//! each run's scene written out and checked by the real scene parser
//! before anything runs.
//!
//! ```toml
//! scene = "reduced-paper.toml"      # relative to this file
//! seeds = [1, 2, 3]                 # the scene kind's seed (reduced.seed, ...)
//!
//! [grid]                            # every combination of these lists
//! table.rotation_hz = [0.3, 0.4, 0.5]
//! wheel.mass_kg = [0.3, 0.45]
//!
//! [[set]]                           # and/or explicit sets, each crossed with the grid
//! reduced.cells = 2048
//! reduced.initial_roughness_m = 2e-4
//!
//! [run]                             # options of `washboard run`
//! rotations = 100                   # (and duration_s, passes)
//!
//! [slurm]                           # resources of each array task
//! time = "00:30:00"
//! ```
//!
//! A parameter is a dotted key into the scene file (`table.rotation_hz`),
//! written as nested keys or as one quoted key. Every error names the
//! spec's line: unknown parameters, empty lists, values the scene rejects
//! (out of range, wrong type), runs whose combination the scene rejects.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use toml::de::{DeTable, DeValue};
use washboard_session::{RigConfig, RigKind};

/// The spec file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    /// The base scene, relative to the spec.
    scene: toml::Spanned<PathBuf>,
    /// Where the sweep's runs go, relative to the spec. Default: a
    /// directory named after the spec, beside it.
    #[serde(default)]
    output: Option<PathBuf>,
    /// Seeds: every parameter set runs once per seed. Default: the
    /// scene's own seed, once.
    #[serde(default)]
    seeds: Option<toml::Spanned<Vec<u64>>>,
    /// Lists whose every combination runs. Default: none.
    #[serde(default)]
    grid: Option<toml::Table>,
    /// Explicit parameter sets, each crossed with the grid. Default: none.
    #[serde(default, rename = "set")]
    sets: Vec<toml::Table>,
    #[serde(default)]
    run: RunOptions,
    #[serde(default)]
    slurm: SlurmOptions,
}

/// Options handed to `washboard run` for every run of the sweep.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunOptions {
    /// `--rotations`: stop after this many rotations. Default: the
    /// scene's own length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotations: Option<u32>,
    /// `--duration`: stop after this many seconds. Default: the scene's
    /// own length.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_positive"
    )]
    pub duration_s: Option<f64>,
    /// `--passes`: DEM scenes, passes of the wheel. Default: the scene's
    /// `passes`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub passes: Option<u32>,
}

impl RunOptions {
    /// The command-line arguments of `washboard run` these options mean.
    pub fn args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(n) = self.rotations {
            args.extend(["--rotations".to_string(), n.to_string()]);
        }
        if let Some(d) = self.duration_s {
            args.extend(["--duration".to_string(), d.to_string()]);
        }
        if let Some(p) = self.passes {
            args.extend(["--passes".to_string(), p.to_string()]);
        }
        args
    }
}

fn optional_positive<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v > 0.0 {
        Ok(Some(v))
    } else {
        Err(serde::de::Error::custom(format!(
            "{v} is out of range: must be a finite number > 0"
        )))
    }
}

/// Resources of each Slurm array task (`--emit slurm`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlurmOptions {
    /// Job name. Default: `washboard-sweep`.
    #[serde(default = "default_job_name", deserialize_with = "slurm_word")]
    pub job_name: String,
    /// Wall-clock limit of one task, as Slurm reads it (`MM`, `HH:MM:SS`,
    /// `D-HH:MM:SS`). Default: `01:00:00`.
    #[serde(default = "default_time", deserialize_with = "slurm_time")]
    pub time: String,
    /// CPUs per task. Default: 1.
    #[serde(default = "default_cpus", deserialize_with = "at_least_one")]
    pub cpus_per_task: u32,
    /// Memory per task (`--mem`, e.g. `2G`). Default: the cluster's.
    #[serde(default, deserialize_with = "slurm_mem")]
    pub mem: Option<String>,
    /// Default: the cluster's default partition.
    #[serde(default, deserialize_with = "optional_slurm_word")]
    pub partition: Option<String>,
    /// Default: the user's default account.
    #[serde(default, deserialize_with = "optional_slurm_word")]
    pub account: Option<String>,
    /// At most this many tasks at once (`--array=...%N`). Default: no limit.
    #[serde(default, deserialize_with = "optional_at_least_one")]
    pub max_parallel: Option<u32>,
    /// Further `#SBATCH` options, verbatim (e.g. `"--qos=short"`).
    /// Default: none.
    #[serde(default, deserialize_with = "slurm_extra")]
    pub extra: Vec<String>,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        SlurmOptions {
            job_name: default_job_name(),
            time: default_time(),
            cpus_per_task: default_cpus(),
            mem: None,
            partition: None,
            account: None,
            max_parallel: None,
            extra: Vec::new(),
        }
    }
}

fn default_job_name() -> String {
    "washboard-sweep".into()
}
fn default_time() -> String {
    "01:00:00".into()
}
fn default_cpus() -> u32 {
    1
}

fn custom<E: serde::de::Error>(msg: String) -> E {
    E::custom(msg)
}

// The Slurm values end up in a shell script: only characters that cannot
// break out of an `#SBATCH` line are accepted.
fn slurm_word<'de, D: serde::Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let s = String::deserialize(d)?;
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.,".contains(c))
    {
        Ok(s)
    } else {
        Err(custom(format!(
            "`{s}`: use letters, digits and - _ . , only"
        )))
    }
}
fn optional_slurm_word<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    slurm_word(d).map(Some)
}
fn slurm_time<'de, D: serde::Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let s = String::deserialize(d)?;
    let ok = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_digit() || c == ':' || c == '-')
        && s.chars().next().is_some_and(|c| c.is_ascii_digit());
    if ok {
        Ok(s)
    } else {
        Err(custom(format!(
            "time `{s}`: must be MM, HH:MM:SS or D-HH:MM:SS"
        )))
    }
}
fn slurm_mem<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    let s = String::deserialize(d)?;
    let digits = s.trim_end_matches(['K', 'M', 'G', 'T']);
    if !digits.is_empty()
        && digits.chars().all(|c| c.is_ascii_digit())
        && s.len() - digits.len() <= 1
    {
        Ok(Some(s))
    } else {
        Err(custom(format!(
            "mem `{s}`: must be a number with an optional K, M, G or T suffix"
        )))
    }
}
fn slurm_extra<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    let v = Vec::<String>::deserialize(d)?;
    for s in &v {
        if !s.starts_with("--")
            || s.chars()
                .any(|c| c.is_control() || "`$;&|<>\\\"'".contains(c))
        {
            return Err(custom(format!(
                "extra `{s}`: must be one `--option[=value]` without shell characters"
            )));
        }
    }
    Ok(v)
}
fn at_least_one<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if v >= 1 {
        Ok(v)
    } else {
        Err(custom("must be at least 1".into()))
    }
}
fn optional_at_least_one<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
    at_least_one(d).map(Some)
}

/// One run of a sweep: its parameters and the scene they make.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// Directory name under `runs/`, made from the parameters.
    pub name: String,
    /// Dotted scene key to value, in the order of the spec's keys.
    pub parameters: Vec<(String, toml::Value)>,
    /// The run's scene file, ready to write.
    pub scene_text: String,
}

/// A checked sweep: every run's scene parsed by the scene parser.
#[derive(Debug, Clone)]
pub struct Plan {
    pub spec_path: PathBuf,
    pub scene_path: PathBuf,
    /// Output directory from the spec (already relative to the spec's
    /// directory), if it names one.
    pub output: Option<PathBuf>,
    /// Every parameter key, in column order.
    pub keys: Vec<String>,
    pub runs: Vec<PlannedRun>,
    pub run_options: RunOptions,
    pub slurm: SlurmOptions,
}

/// Where in the spec a value was written.
#[derive(Debug, Clone)]
struct Located {
    key: String,
    value: toml::Value,
    span: Range<usize>,
}

/// A location in a text, for error messages.
fn at(path: &Path, text: &str, span: &Range<usize>) -> String {
    let offset = span.start.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("{}:{line}:{column}", path.display())
}

/// The seed key of each scene kind.
fn seed_key(kind: RigKind) -> Option<&'static str> {
    match kind {
        RigKind::Reduced => Some("reduced.seed"),
        RigKind::Dem => Some("dem.seed"),
        RigKind::Emulated => Some("emulator.seed"),
        RigKind::Physical => None,
    }
}

/// Scene keys that hold paths relative to the scene file; a run's scene
/// lives elsewhere, so they are made absolute.
const PATH_KEYS: &[&str] = &["reduced.calibration", "dem.initial_grains"];

impl Plan {
    /// Reads a spec and its scene, expands the runs and checks every
    /// run's scene. Nothing is written.
    pub fn load(spec_path: &Path) -> anyhow::Result<Plan> {
        let text = std::fs::read_to_string(spec_path)
            .with_context(|| format!("reading sweep spec {}", spec_path.display()))?;
        Self::parse(&text, spec_path)
    }

    pub fn parse(text: &str, spec_path: &Path) -> anyhow::Result<Plan> {
        let spec: SpecFile = toml::from_str(text).map_err(|e| {
            let place = e
                .span()
                .map_or(spec_path.display().to_string(), |s| at(spec_path, text, &s));
            anyhow::anyhow!("{place}: {}", e.message().trim())
        })?;
        // The same text again with spans on every value, to name lines.
        let spanned = DeTable::parse(text)
            .map_err(|e| anyhow::anyhow!("{}: {}", spec_path.display(), e.message().trim()))?;
        let spanned = spanned.get_ref();
        let base_dir = spec_path.parent().unwrap_or(Path::new(""));

        let scene_span = spec.scene.span();
        let scene_path = base_dir.join(spec.scene.get_ref());
        let scene_text = std::fs::read_to_string(&scene_path).with_context(|| {
            format!(
                "{}: reading the scene {}",
                at(spec_path, text, &scene_span),
                scene_path.display()
            )
        })?;
        let base = RigConfig::parse(&scene_text, &scene_path)
            .with_context(|| format!("{}: the scene", at(spec_path, text, &scene_span)))?;
        if base.kind == RigKind::Physical {
            bail!(
                "{}: {} is the physical rig: there is one, so its runs cannot be swept in parallel (sweep an emulated rig or a simulated scene)",
                at(spec_path, text, &scene_span),
                scene_path.display()
            );
        }
        let mut base_table: toml::Table = toml::from_str(&scene_text)
            .with_context(|| format!("reading {}", scene_path.display()))?;
        absolutize_paths(
            &mut base_table,
            scene_path.parent().unwrap_or(Path::new("")),
        );

        // Grid lists and explicit sets, flattened to dotted keys.
        let mut grid: Vec<(String, Vec<Located>)> = Vec::new();
        if let Some(g) = &spec.grid {
            let de = spanned.get("grid").map(|v| v.get_ref());
            let mut leaves = Vec::new();
            flatten(g, de, "", &mut leaves);
            for Leaf {
                key,
                value,
                span,
                items: spans,
            } in leaves
            {
                let toml::Value::Array(items) = value else {
                    bail!(
                        "{}: grid parameter `{key}` must be a list of values (a single value goes in a [[set]])",
                        at(spec_path, text, &span)
                    );
                };
                if items.is_empty() {
                    bail!(
                        "{}: grid parameter `{key}` has an empty list: nothing would run",
                        at(spec_path, text, &span)
                    );
                }
                let values = items
                    .into_iter()
                    .enumerate()
                    .map(|(i, value)| Located {
                        key: key.clone(),
                        value,
                        span: spans.get(i).cloned().unwrap_or(span.clone()),
                    })
                    .collect();
                grid.push((key, values));
            }
        }
        let mut sets: Vec<Vec<Located>> = Vec::new();
        let de_sets = spanned
            .get("set")
            .and_then(|v| v.get_ref().as_array())
            .map(|a| a.iter().map(|v| v.get_ref()).collect::<Vec<_>>())
            .unwrap_or_default();
        for (i, set) in spec.sets.iter().enumerate() {
            let de = de_sets.get(i).copied();
            let mut leaves = Vec::new();
            flatten(set, de, "", &mut leaves);
            if leaves.is_empty() {
                let span = spanned.get("set").map_or(0..0, |v| v.span());
                bail!(
                    "{}: [[set]] number {} sets no parameter",
                    at(spec_path, text, &span),
                    i + 1
                );
            }
            sets.push(
                leaves
                    .into_iter()
                    .map(|l| Located {
                        key: l.key,
                        value: l.value,
                        span: l.span,
                    })
                    .collect(),
            );
        }

        // Seeds: one more grid dimension, on the kind's seed key.
        if let Some(seeds) = &spec.seeds {
            let span = seeds.span();
            let Some(key) = seed_key(base.kind) else {
                bail!(
                    "{}: seeds: a `{}` scene has no seed",
                    at(spec_path, text, &span),
                    base.kind.as_str()
                );
            };
            if seeds.get_ref().is_empty() {
                bail!(
                    "{}: seeds is an empty list: nothing would run",
                    at(spec_path, text, &span)
                );
            }
            let spans = spanned
                .get("seeds")
                .and_then(|v| v.get_ref().as_array())
                .map(|a| a.iter().map(|v| v.span()).collect::<Vec<_>>())
                .unwrap_or_default();
            let values = seeds
                .get_ref()
                .iter()
                .enumerate()
                .map(|(i, &s)| {
                    Ok(Located {
                        key: key.to_string(),
                        value: toml::Value::Integer(i64::try_from(s).with_context(|| {
                            format!("{}: seed {s} is too large", at(spec_path, text, &span))
                        })?),
                        span: spans.get(i).cloned().unwrap_or(span.clone()),
                    })
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            grid.push((key.to_string(), values));
        }

        if grid.is_empty() && sets.is_empty() {
            bail!(
                "{}: the spec sweeps nothing: give [grid] lists, [[set]] tables or seeds",
                spec_path.display()
            );
        }

        // Column order: set keys as they first appear, then the grid's
        // (the seed last), as the runs are nested.
        let mut keys: Vec<String> = Vec::new();
        for set in &sets {
            for l in set {
                if !keys.contains(&l.key) {
                    keys.push(l.key.clone());
                }
            }
        }
        for (k, _) in &grid {
            keys.push(k.clone());
        }
        // A key given twice would silently override itself.
        let grid_keys: BTreeSet<&str> = grid.iter().map(|(k, _)| k.as_str()).collect();
        if grid_keys.len() != grid.len() {
            let mut seen = BTreeSet::new();
            for (k, v) in &grid {
                if !seen.insert(k.as_str()) {
                    bail!(
                        "{}: `{k}` is swept twice (is it also the seed?)",
                        at(spec_path, text, &v[0].span)
                    );
                }
            }
        }
        for set in &sets {
            for l in set {
                if grid_keys.contains(l.key.as_str()) {
                    bail!(
                        "{}: `{}` is both in a [[set]] and in the grid or seeds",
                        at(spec_path, text, &l.span),
                        l.key
                    );
                }
            }
        }

        // Paths given as values are relative to the spec.
        let spec_dir = std::path::absolute(base_dir).unwrap_or_else(|_| base_dir.to_path_buf());
        for l in grid
            .iter_mut()
            .flat_map(|(_, v)| v.iter_mut())
            .chain(sets.iter_mut().flatten())
        {
            if PATH_KEYS.contains(&l.key.as_str())
                && let toml::Value::String(p) = &mut l.value
                && Path::new(p.as_str()).is_relative()
            {
                *p = spec_dir.join(p.as_str()).display().to_string();
            }
        }

        // Every single value against the base scene first, so an error
        // names the value's own line.
        let check_one = |l: &Located| -> anyhow::Result<()> {
            let mut table = base_table.clone();
            set_key(&mut table, &l.key)
                .map(|slot| *slot = l.value.clone())
                .map_err(|e| {
                    anyhow::anyhow!(
                        "{}: parameter `{}`: {e}",
                        at(spec_path, text, &l.span),
                        l.key
                    )
                })?;
            let scene = toml::to_string(&table)?;
            if let Err(e) = RigConfig::parse(&scene, &scene_path) {
                bail!(
                    "{}: parameter `{}` = {}: not valid in the scene {}: {}",
                    at(spec_path, text, &l.span),
                    l.key,
                    l.value,
                    scene_path.display(),
                    scene_message(&e)
                );
            }
            Ok(())
        };
        for (_, values) in &grid {
            values.iter().try_for_each(check_one)?;
        }
        sets.iter().flatten().try_for_each(check_one)?;

        // The runs: sets (or one empty set) crossed with the grid.
        let set_choices: Vec<Vec<Located>> = if sets.is_empty() {
            vec![Vec::new()]
        } else {
            sets
        };
        let mut combos: Vec<Vec<Located>> = Vec::new();
        for set in &set_choices {
            let mut partial: Vec<Vec<Located>> = vec![set.clone()];
            for (_, values) in &grid {
                partial = partial
                    .into_iter()
                    .flat_map(|p| {
                        values.iter().map(move |v| {
                            let mut q = p.clone();
                            q.push(v.clone());
                            q
                        })
                    })
                    .collect();
            }
            combos.extend(partial);
        }
        let short = short_names(&keys);
        let mut runs = Vec::with_capacity(combos.len());
        let mut names = BTreeMap::<String, usize>::new();
        for combo in combos {
            let mut table = base_table.clone();
            for l in &combo {
                if let Ok(slot) = set_key(&mut table, &l.key) {
                    *slot = l.value.clone();
                }
            }
            let scene = toml::to_string(&table)?;
            if let Err(e) = RigConfig::parse(&scene, &scene_path) {
                let places: Vec<String> =
                    combo.iter().map(|l| at(spec_path, text, &l.span)).collect();
                bail!(
                    "{}: the run {} is not a valid scene: {}",
                    places.join(", "),
                    describe(
                        &combo
                            .iter()
                            .map(|l| (l.key.clone(), l.value.clone()))
                            .collect::<Vec<_>>()
                    ),
                    scene_message(&e)
                );
            }
            // Parameters in column order.
            let mut parameters: Vec<(String, toml::Value)> = Vec::new();
            for k in &keys {
                if let Some(l) = combo.iter().find(|l| &l.key == k) {
                    parameters.push((k.clone(), l.value.clone()));
                }
            }
            let mut name = run_name(&parameters, &short);
            let n = names.entry(name.clone()).or_insert(0);
            *n += 1;
            if *n > 1 {
                name = format!("{name}_{n}");
            }
            let header = format!(
                "# Made by `washboard sweep` from {} (scene {}): {}\n",
                spec_path.display(),
                scene_path.display(),
                describe(&parameters)
            );
            runs.push(PlannedRun {
                name,
                parameters,
                scene_text: header + &scene,
            });
        }
        Ok(Plan {
            spec_path: spec_path.to_path_buf(),
            scene_path,
            output: spec.output.map(|o| base_dir.join(o)),
            keys,
            runs,
            run_options: spec.run,
            slurm: spec.slurm,
        })
    }
}

/// The scene parser's message without the temporary file's place.
fn scene_message(e: &washboard_session::Error) -> String {
    match e {
        washboard_session::Error::Toml { key, message, .. } => match key {
            Some(k) => format!("key `{k}`: {message}"),
            None => message.clone(),
        },
        other => other.to_string(),
    }
}

/// `a.b = 1, c.d = 2`.
pub fn describe(parameters: &[(String, toml::Value)]) -> String {
    parameters
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A value of the spec with where it was written.
#[derive(Debug)]
struct Leaf {
    key: String,
    value: toml::Value,
    span: Range<usize>,
    /// The spans of its elements, when it is a list.
    items: Vec<Range<usize>>,
}

/// Leaves of a (possibly nested) table as dotted keys, with the span of
/// each value in the spanned copy of the same table.
fn flatten(table: &toml::Table, de: Option<&DeValue<'_>>, prefix: &str, out: &mut Vec<Leaf>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let de_v = de
            .and_then(|d| d.as_table())
            .and_then(|t| t.get(k.as_str()));
        match v {
            toml::Value::Table(t) => flatten(t, de_v.map(|s| s.get_ref()), &key, out),
            other => {
                let span = de_v.map_or(0..0, |s| s.span());
                let items = de_v
                    .and_then(|s| s.get_ref().as_array())
                    .map(|a| a.iter().map(|e| e.span()).collect())
                    .unwrap_or_default();
                out.push(Leaf {
                    key,
                    value: other.clone(),
                    span,
                    items,
                });
            }
        }
    }
}

/// The slot a dotted key names in a scene table, creating missing
/// sections (the scene parser then says whether they may exist).
fn set_key<'a>(table: &'a mut toml::Table, key: &str) -> Result<&'a mut toml::Value, String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("empty part in the dotted key".into());
    }
    let (last, sections) = parts.split_last().ok_or("empty key")?;
    let mut t = table;
    let mut path = String::new();
    for s in sections {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(s);
        let entry = t
            .entry(s.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => return Err(format!("`{path}` in the scene is a value, not a section")),
        };
    }
    if matches!(t.get(*last), Some(toml::Value::Table(_))) {
        return Err(format!("`{key}` in the scene is a section, not a value"));
    }
    Ok(t.entry(last.to_string())
        .or_insert(toml::Value::Boolean(false)))
}

/// Paths inside the scene are relative to the scene file; the run's copy
/// lives elsewhere.
fn absolutize_paths(table: &mut toml::Table, scene_dir: &Path) {
    let scene_dir = std::path::absolute(scene_dir).unwrap_or_else(|_| scene_dir.to_path_buf());
    for key in PATH_KEYS {
        let Some((section, field)) = key.split_once('.') else {
            continue;
        };
        if let Some(toml::Value::Table(t)) = table.get_mut(section)
            && let Some(toml::Value::String(p)) = t.get_mut(field)
            && Path::new(p.as_str()).is_relative()
        {
            *p = scene_dir.join(p.as_str()).display().to_string();
        }
    }
}

/// The last part of each key, unless two keys share it.
fn short_names(keys: &[String]) -> BTreeMap<String, String> {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    keys.iter()
        .map(|k| {
            let l = last(k);
            let clash = keys.iter().filter(|o| last(o) == l).count() > 1;
            (k.clone(), if clash { k.clone() } else { l })
        })
        .collect()
}

/// `rotation_hz=0.3_seed=2`: readable, stable when the spec grows (a run
/// keeps its directory, so resuming finds it).
fn run_name(parameters: &[(String, toml::Value)], short: &BTreeMap<String, String>) -> String {
    let value = |v: &toml::Value| match v {
        // Paths by their file name.
        toml::Value::String(s) => Path::new(s)
            .file_name()
            .map_or(s.clone(), |n| n.to_string_lossy().into_owned()),
        other => other.to_string(),
    };
    let name = parameters
        .iter()
        .map(|(k, v)| format!("{}={}", short.get(k).unwrap_or(k), value(v)))
        .collect::<Vec<_>>()
        .join("_");
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "=._-+".contains(c) {
                c
            } else {
                '-'
            }
        })
        .collect();
    if clean.is_empty() {
        "run".into()
    } else {
        clean
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The shipped reduced-model scene (its [reduced] section last), with
    /// a calibration path relative to it.
    fn scene() -> String {
        let path = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap())
            .join("../../rig-config/reduced-paper.toml");
        std::fs::read_to_string(path).unwrap() + "calibration = \"cal.toml\"\n"
    }

    /// A spec beside the test scene; returns the parse result.
    fn plan(spec: &str) -> anyhow::Result<Plan> {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("scene.toml"), scene()).unwrap();
        let path = dir.path().join("spec.toml");
        std::fs::write(&path, spec).unwrap();
        Plan::load(&path)
    }

    fn err(spec: &str) -> String {
        format!("{:#}", plan(spec).unwrap_err())
    }

    fn params(p: &Plan) -> Vec<String> {
        p.runs.iter().map(|r| describe(&r.parameters)).collect()
    }

    #[test]
    fn a_grid_is_every_combination_crossed_with_seeds() {
        let p = plan(
            "scene = \"scene.toml\"\nseeds = [1, 2]\n[grid]\ntable.rotation_hz = [0.3, 0.5]\n\"wheel.mass_kg\" = [0.4, 0.6, 0.8]\n",
        )
        .unwrap();
        assert_eq!(p.runs.len(), 12);
        assert_eq!(
            p.keys,
            ["table.rotation_hz", "wheel.mass_kg", "reduced.seed"]
        );
        let all = params(&p);
        assert_eq!(
            all[0],
            "table.rotation_hz = 0.3, wheel.mass_kg = 0.4, reduced.seed = 1"
        );
        assert_eq!(
            all[11],
            "table.rotation_hz = 0.5, wheel.mass_kg = 0.8, reduced.seed = 2"
        );
        let distinct: BTreeSet<&String> = all.iter().collect();
        assert_eq!(distinct.len(), 12);
        // Each run's scene carries its values, parses, and its
        // calibration path now points beside the base scene.
        let r = &p.runs[11];
        assert_eq!(r.name, "rotation_hz=0.5_mass_kg=0.8_seed=2");
        let c = RigConfig::parse(&r.scene_text, Path::new("x")).unwrap();
        assert_eq!(c.table.as_ref().unwrap().rotation_hz, 0.5);
        assert_eq!(c.wheel.as_ref().unwrap().mass_kg, 0.8);
        let red = c.reduced.as_ref().unwrap();
        assert_eq!(red.seed, 2);
        let cal = red.calibration.as_ref().unwrap();
        assert!(cal.is_absolute() && cal.ends_with("cal.toml"), "{cal:?}");
    }

    #[test]
    fn explicit_sets_run_as_written_and_cross_the_grid() {
        let p = plan(
            "scene = \"scene.toml\"\n[[set]]\ntable.rotation_hz = 0.3\nwheel.mass_kg = 0.4\n[[set]]\ntable.rotation_hz = 0.7\n",
        )
        .unwrap();
        assert_eq!(
            params(&p),
            [
                "table.rotation_hz = 0.3, wheel.mass_kg = 0.4",
                "table.rotation_hz = 0.7"
            ]
        );
        let p = plan(
            "scene = \"scene.toml\"\nseeds = [4, 5]\n[[set]]\ntable.rotation_hz = 0.3\n[[set]]\ntable.rotation_hz = 0.7\n",
        )
        .unwrap();
        assert_eq!(p.runs.len(), 4);
        assert_eq!(params(&p)[3], "table.rotation_hz = 0.7, reduced.seed = 5");
    }

    #[test]
    fn an_unknown_parameter_names_its_line() {
        let e = err("scene = \"scene.toml\"\n[grid]\nwheel.colour = [1, 2]\n");
        assert!(e.contains("spec.toml:3:"), "{e}");
        assert!(
            e.contains("wheel.colour") && e.contains("unknown field"),
            "{e}"
        );
        let e = err("scene = \"scene.toml\"\n\n[[set]]\ntabel.rotation_hz = 0.3\n");
        assert!(e.contains("spec.toml:4:"), "{e}");
        assert!(e.contains("tabel"), "{e}");
    }

    #[test]
    fn an_empty_list_names_its_line() {
        let e =
            err("scene = \"scene.toml\"\n[grid]\ntable.rotation_hz = [0.3]\nwheel.mass_kg = []\n");
        assert!(
            e.contains("spec.toml:4:") && e.contains("empty list"),
            "{e}"
        );
        let e = err("scene = \"scene.toml\"\n\nseeds = []\n");
        assert!(
            e.contains("spec.toml:3:") && e.contains("empty list"),
            "{e}"
        );
        let e = err("scene = \"scene.toml\"\n");
        assert!(e.contains("sweeps nothing"), "{e}");
    }

    #[test]
    fn a_value_out_of_the_scenes_range_names_its_own_line() {
        // The third value of a list written over several lines.
        let e =
            err("scene = \"scene.toml\"\n[grid]\nwheel.mass_kg = [\n  0.3,\n  0.4,\n  -0.5,\n]\n");
        assert!(e.contains("spec.toml:6:3"), "{e}");
        assert!(e.contains("> 0"), "{e}");
        // Wrong type, in a set.
        let e = err("scene = \"scene.toml\"\n[[set]]\nwheel.mass_kg = \"heavy\"\n");
        assert!(e.contains("spec.toml:3:"), "{e}");
        // A combination the scene rejects names every value of the run.
        let e = err(
            "scene = \"scene.toml\"\n[[set]]\ntable.diameter_m = 0.97\ntable.track_radius_m = 0.49\n",
        );
        assert!(
            e.contains("spec.toml:3:") && e.contains("spec.toml:4:"),
            "{e}"
        );
        assert!(e.contains("outside a table"), "{e}");
    }

    #[test]
    fn spec_mistakes_name_their_line() {
        let e = err("scene = \"scene.toml\"\ncolour = 1\n[grid]\ntable.rotation_hz = [0.3]\n");
        assert!(e.contains("spec.toml:2:") && e.contains("colour"), "{e}");
        let e = err("scene = \"scene.toml\"\n[grid]\ntable.rotation_hz = 0.3\n");
        assert!(
            e.contains("spec.toml:3:") && e.contains("must be a list"),
            "{e}"
        );
        let e = err("scene = \"nope.toml\"\nseeds = [1]\n");
        assert!(e.contains("spec.toml:1:") && e.contains("nope.toml"), "{e}");
        let e = err("scene = \"scene.toml\"\nseeds = [1]\n[[set]]\nreduced.seed = 3\n");
        assert!(
            e.contains("spec.toml:4:") && e.contains("reduced.seed"),
            "{e}"
        );
        let e = err("scene = \"scene.toml\"\nseeds = [1]\n[slurm]\ntime = \"1h; rm -rf /\"\n");
        assert!(e.contains("spec.toml:4:"), "{e}");
        // The shipped physical rig: one table, no parallel runs.
        let dir = tempfile::tempdir().unwrap();
        let spec = dir.path().join("spec.toml");
        let rig = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap())
            .join("../../rig-config/paper-rig.toml");
        std::fs::write(
            &spec,
            format!(
                "scene = {:?}\n[grid]\ntable.rotation_hz = [0.3]\n",
                rig.display().to_string()
            ),
        )
        .unwrap();
        let e = format!("{:#}", Plan::load(&spec).unwrap_err());
        assert!(
            e.contains("spec.toml:1:") && e.contains("physical rig"),
            "{e}"
        );
    }
}
