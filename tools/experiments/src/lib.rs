//! `tendon experiment list` / `tendon experiment <name> --out DIR`: the papers' figures, reproduced by
//! running the multi-process stack (launch configs from the share folder's `launch-configs/`, lockstep,
//! recorded to a bag) and analysing the bag. Each experiment writes its PNG plots and `results.json`
//! (every figure it states, its target, whether it holds, the target's source; `tendon_report::Results`)
//! into DIR. The `tendon` binary only dispatches here.
//!
//! One module per system (`amasc`, `sea`, `quadruped`, `hopper`), one for real time (`realtime`)
//! and `faults` (issue 16), each a `pub const EXPERIMENTS`.
//! Every target lives in `targets.yaml` ([`targets`]): the code records a figure by its row's key.
//! DDS runs only inside a private network namespace: `tendon experiment` re-executes itself under
//! `unshare -n` with loopback only unless it already runs in one (`TENDON_ONLY_LOOPBACK=1`).

pub mod targets;

pub mod amasc;
pub mod faults;
pub mod hopper;
pub mod quadruped;
pub mod realtime;
pub mod sea;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, bail, Context as _};
use tendon_bag::{Bag, MessageFilter};
use tendon_msgs::RosMessage;
pub use tendon_report::{
    plot::{self, Chart, Series, Style},
    Results, Target,
};

use tendon_launch as launch;

/// One reproducible experiment.
#[derive(Debug)]
pub struct Experiment {
    /// Command name (`tendon experiment <name>`), snake_case, prefixed by its system.
    pub name: &'static str,
    /// The issue that asks for it.
    pub issue: u32,
    /// One line: which paper figure, what is run.
    pub about: &'static str,
    pub run: fn(&mut Ctx) -> anyhow::Result<Results>,
    /// The keys of every figure `run` may record: exactly this experiment's rows of `targets.yaml`
    /// (checked by this crate's tests).
    pub figures: &'static [&'static str],
}

/// Every experiment, in issue order.
pub fn all() -> Vec<&'static Experiment> {
    let mut v: Vec<&'static Experiment> = Vec::new();
    for set in
        [amasc::EXPERIMENTS, sea::EXPERIMENTS, quadruped::EXPERIMENTS, hopper::EXPERIMENTS, realtime::EXPERIMENTS, faults::EXPERIMENTS]
    {
        v.extend(set.iter());
    }
    v.sort_by_key(|e| e.issue);
    v
}

pub fn find(name: &str) -> Option<&'static Experiment> {
    all().into_iter().find(|e| e.name == name)
}

/// What an experiment can use: its output folder and a way to run the stack.
#[derive(Debug)]
pub struct Ctx {
    /// The experiment's output folder (exists).
    pub out: PathBuf,
    /// Where launch configs are looked up.
    pub launch_dir: PathBuf,
    /// Print launcher progress and node output.
    pub verbose: bool,
    runs: usize,
    /// `--duration-s`: seconds per run, for the experiments that take one ([`Ctx::duration_s`]).
    duration_s: Option<f64>,
    duration_used: bool,
}

/// One finished run of the stack.
#[derive(Debug)]
pub struct StackRun {
    /// The recorded bag folder.
    pub bag: PathBuf,
    /// `TENDON_SUMMARY` objects by node label.
    pub summaries: Vec<(String, serde_json::Value)>,
    /// Node output, one file per node.
    pub log_dir: PathBuf,
}

/// The folder holding the launch configs: `TENDON_LAUNCH_DIR`, else the share folder's
/// (`tendon_share`: `TENDON_SHARE`, an install prefix, or the source tree).
pub fn default_launch_dir() -> Result<PathBuf, tendon_share::ShareError> {
    if let Some(d) = std::env::var_os("TENDON_LAUNCH_DIR") {
        return Ok(PathBuf::from(d));
    }
    tendon_share::dir(tendon_share::Data::LaunchConfigs)
}

impl Ctx {
    /// The example script `examples/rclpy/<script>` and a Python that can run it (`TENDON_RCLPY_PYTHON`,
    /// else the project venv), if that Python imports rclpy and `imports` (a Python import statement);
    /// `None` (the rclpy variant is skipped, and the experiment says so) otherwise.
    pub fn rclpy_script(&self, script: &str, imports: &str) -> Option<(std::path::PathBuf, std::path::PathBuf)> {
        let root = self.launch_dir.join("..");
        let script = root.join("examples/rclpy").join(script);
        let py = std::env::var_os("TENDON_RCLPY_PYTHON").map(std::path::PathBuf::from).unwrap_or_else(|| root.join(".venv/bin/python3"));
        let ok = script.is_file()
            && std::process::Command::new(&py)
                .args(["-c", &format!("import rclpy; {imports}")])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .status()
                .is_ok_and(|st| st.success());
        ok.then_some((py, script))
    }

    pub fn new(out: PathBuf, launch_dir: PathBuf, verbose: bool) -> anyhow::Result<Self> {
        std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
        Ok(Ctx { out, launch_dir, verbose, runs: 0, duration_s: None, duration_used: false })
    }

    /// `--duration-s` if given; marks it used (an experiment that never asks gets a warning).
    pub fn duration_s(&mut self) -> Option<f64> {
        self.duration_used = true;
        self.duration_s
    }

    /// Runs `config` (a file in the launch folder) to its end with launch `args` (`name`, value) and extra
    /// `params` (`node`, dotted param, YAML value), recording into `<out>/bags/<label>`. The config must
    /// have a `record:` section whose `enabled`/`output` follow the `record` / `bag_dir` args (as
    /// `default.yaml`). Fails if any node fails.
    pub fn launch(
        &mut self,
        label: &str,
        config: &str,
        args: &[(&str, String)],
        params: &[(&str, &str, String)],
    ) -> anyhow::Result<StackRun> {
        self.runs += 1;
        let bag = self.out.join("bags").join(label);
        if bag.exists() {
            std::fs::remove_dir_all(&bag).with_context(|| format!("cannot replace {}", bag.display()))?;
        }
        std::fs::create_dir_all(self.out.join("bags")).context("bags folder")?;
        let log_dir = self.out.join("logs").join(label);
        std::fs::create_dir_all(&log_dir).context("logs folder")?;
        let mut largs: Vec<(String, String)> = vec![("record".into(), "true".into()), ("bag_dir".into(), bag.display().to_string())];
        largs.extend(args.iter().map(|(k, v)| (k.to_string(), v.clone())));
        let file = self.launch_dir.join(config);
        let cfg = launch::load(&file, &largs).map_err(|e| anyhow!("{e}"))?;
        let mut extra = Vec::new();
        for (node, p, v) in params {
            let value: serde_yaml_ng::Value = serde_yaml_ng::from_str(v).with_context(|| format!("param {node}:{p}={v} is not YAML"))?;
            extra.push((node.to_string(), p.to_string(), value));
        }
        let opts =
            launch::LaunchOptions { extra_params: extra, quiet: !self.verbose, log_dir: Some(log_dir.clone()), ..Default::default() };
        if self.verbose {
            eprintln!("[experiment] run {label}: {}", file.display());
        }
        let outcome = launch::run(&cfg, &opts).map_err(|e| anyhow!("{e}"))?;
        if !outcome.success() {
            bail!("run {label} ({config}) failed: {}; node logs in {}", outcome.problems.join("; "), log_dir.display());
        }
        if !bag.join("metadata.yaml").exists() {
            bail!("run {label} ({config}) recorded no bag at {} (does the config have a record: section using bag_dir?)", bag.display());
        }
        Ok(StackRun { bag, summaries: outcome.summaries, log_dir })
    }

    /// Draws `panels` to `<out>/<file>` and lists the file in `results.plots`.
    pub fn plot(&self, results: &mut Results, file: &str, panels: &[Chart]) -> anyhow::Result<()> {
        plot::save(&self.out.join(file), panels)?;
        results.plots.push(file.to_string());
        Ok(())
    }
}

impl StackRun {
    /// The last summary a node (label or fully-qualified name) printed.
    pub fn summary(&self, node: &str) -> Option<&serde_json::Value> {
        self.summaries.iter().rev().find(|(n, _)| n == node || n.ends_with(&format!("/{node}"))).map(|(_, v)| v)
    }

    /// Every message of `topic`, decoded as `T`, in log order.
    pub fn messages<T: RosMessage>(&self, topic: &str) -> anyhow::Result<Vec<T>> {
        bag_messages(&self.bag, topic)
    }
}

/// Every message of `topic` in the bag at `path`, decoded as `T` (the stored type must be `T`'s).
pub fn bag_messages<T: RosMessage>(path: &Path, topic: &str) -> anyhow::Result<Vec<T>> {
    let bag = Bag::open(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let filter = MessageFilter { topics: Some(vec![topic.to_string()]), ..Default::default() };
    let mut out = Vec::new();
    for m in bag.messages(&filter).map_err(|e| anyhow!("{}: {e}", path.display()))? {
        let m = m.map_err(|e| anyhow!("{}: {e}", path.display()))?;
        if &*m.type_name != T::TYPE_NAME {
            bail!("{topic} in {} has type {}, not {}", path.display(), m.type_name, T::TYPE_NAME);
        }
        out.push(from_cdr::<T>(&m.data).with_context(|| format!("decoding {topic} at {} ns", m.log_time_ns))?);
    }
    Ok(out)
}

/// A serialized ROS 2 message (4-byte encapsulation header, then CDR) as `T`.
pub fn from_cdr<T: RosMessage>(bytes: &[u8]) -> anyhow::Result<T> {
    if bytes.len() < 4 {
        bail!("{} bytes is shorter than the CDR encapsulation header", bytes.len());
    }
    let v = match bytes[1] {
        0x01 => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&bytes[4..]),
        0x00 => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(&bytes[4..]),
        k => bail!("unknown CDR encapsulation kind {k:#x}"),
    };
    Ok(v.map_err(|e| anyhow!("{e}"))?.0)
}

/// Re-executes this process in a fresh network namespace with only loopback (the project's network
/// rule), unless it already runs in one. Returns `None` when the caller should go on (already isolated),
/// or the child's exit code.
pub fn ensure_private_netns() -> Option<ExitCode> {
    if std::env::var("TENDON_ONLY_LOOPBACK").as_deref() == Ok("1") {
        return None;
    }
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("tendon experiment: cannot find own executable: {e}");
            return Some(ExitCode::from(2));
        }
    };
    let script = "set -e; ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo; exec \"$@\"";
    let status = std::process::Command::new("unshare")
        .args(["-n", "--", "sh", "-c", script, "in-netns"])
        .arg(exe)
        .args(std::env::args_os().skip(1))
        .env("TENDON_ONLY_LOOPBACK", "1")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .status();
    match status {
        Ok(s) => Some(ExitCode::from(u8::try_from(s.code().unwrap_or(1)).unwrap_or(1))),
        Err(e) => {
            eprintln!("tendon experiment: cannot create a private network namespace (unshare -n; needs root): {e}");
            Some(ExitCode::from(2))
        }
    }
}

/// `tendon experiment` arguments.
#[derive(Debug, clap::Args)]
pub struct ExperimentArgs {
    /// Experiment name, `list`, or `targets` (print every experiment's targets table).
    pub name: String,
    /// Output folder (plots, results.json, bags, logs).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Folder of launch configs (default: `TENDON_LAUNCH_DIR`, else the share folder's launch-configs/).
    #[arg(long, value_name = "DIR")]
    pub launch_dir: Option<PathBuf>,
    /// Forward node output and launcher progress.
    #[arg(long, short)]
    pub verbose: bool,
    /// Seconds per run, for experiments that take one (`realtime_jitter`: per cell, default 10).
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
}

/// Exit codes: 0 every figure holds; 1 the experiment ran and some figure does not hold (or it failed);
/// 2 bad command line.
pub fn run(a: &ExperimentArgs) -> ExitCode {
    if a.name == "list" {
        for e in all() {
            println!("{:<28} issue {:>2}  {}", e.name, e.issue, e.about);
        }
        return ExitCode::SUCCESS;
    }
    if a.name == "targets" {
        return match targets_markdown() {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(err) => {
                eprintln!("tendon experiment targets: {err:#}");
                ExitCode::from(1)
            }
        };
    }
    let Some(e) = find(&a.name) else {
        let names: Vec<&str> = all().iter().map(|e| e.name).collect();
        eprintln!("tendon experiment: no experiment '{}'; known: {}", a.name, names.join(", "));
        return ExitCode::from(2);
    };
    let Some(out) = a.out.clone() else {
        eprintln!("tendon experiment: --out DIR is required");
        return ExitCode::from(2);
    };
    let launch_dir = match a.launch_dir.clone().map_or_else(default_launch_dir, Ok) {
        Ok(d) => d,
        Err(err) => {
            eprintln!("tendon experiment: {err}");
            return ExitCode::from(2);
        }
    };
    if let Some(code) = ensure_private_netns() {
        return code;
    }
    let mut ctx = match Ctx::new(out.clone(), launch_dir, a.verbose) {
        Ok(c) => c,
        Err(err) => {
            eprintln!("tendon experiment: {err:#}");
            return ExitCode::from(2);
        }
    };
    ctx.duration_s = a.duration_s;
    let t0 = std::time::Instant::now();
    let result = (e.run)(&mut ctx);
    if a.duration_s.is_some() && !ctx.duration_used {
        eprintln!("tendon experiment {}: --duration-s is ignored (this experiment has a fixed length)", e.name);
    }
    match result {
        Ok(mut r) => {
            r.data("wall_s", t0.elapsed().as_secs_f64());
            r.data("stack_runs", ctx.runs);
            if let Err(err) = r.write(&out) {
                eprintln!("tendon experiment: {err}");
                return ExitCode::from(1);
            }
            print!("{}", r.table());
            println!("results: {}", out.join("results.json").display());
            if r.all_hold() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(err) => {
            eprintln!("tendon experiment {}: failed: {err:#}", e.name);
            ExitCode::from(1)
        }
    }
}

/// Every experiment's rows of `targets.yaml` as Markdown tables (`tendon experiment targets`).
pub fn targets_markdown() -> anyhow::Result<String> {
    use std::fmt::Write as _;
    let table = targets::table()?;
    let mut s = String::new();
    for e in all() {
        writeln!(s, "## {} (issue {})\n\n{}\n", e.name, e.issue, e.about)?;
        writeln!(s, "| figure | unit | target | source | paper |\n|---|---|---|---|---|")?;
        for row in table.rows(e.name) {
            let paper = match (&row.paper, &row.paper_by) {
                (Some(targets::Paper::One(v)), _) => format!("{v}"),
                (Some(targets::Paper::By(m)), Some(by)) => m.iter().map(|(k, v)| format!("{by} {k}: {v}")).collect::<Vec<_>>().join(", "),
                _ => String::new(),
            };
            let cell = |t: &str| t.replace('|', "\\|");
            writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                cell(&row.figure),
                cell(&row.unit),
                cell(&row.target_text()),
                cell(row.source.trim()),
                paper
            )?;
        }
        s.push('\n');
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use std::collections::BTreeSet;

    use super::*;

    /// The experiment modules' sources, to check what the code records (no DDS, no run).
    const SOURCES: [(&str, &str, &[Experiment]); 6] = [
        ("amasc", include_str!("amasc.rs"), amasc::EXPERIMENTS),
        ("sea", include_str!("sea.rs"), sea::EXPERIMENTS),
        ("quadruped", include_str!("quadruped.rs"), quadruped::EXPERIMENTS),
        ("hopper", include_str!("hopper.rs"), hopper::EXPERIMENTS),
        ("realtime", include_str!("realtime.rs"), realtime::EXPERIMENTS),
        ("faults", include_str!("faults.rs"), faults::EXPERIMENTS),
    ];

    /// The string literals that follow `pattern` in `src`, across whitespace as rustfmt may break the
    /// call (`.record(` + `"key"` → `key`).
    fn literals_after<'a>(src: &'a str, pattern: &str) -> Vec<&'a str> {
        src.match_indices(pattern).filter_map(|(i, _)| src[i + pattern.len()..].trim_start().strip_prefix('"')?.split('"').next()).collect()
    }

    #[test]
    fn each_experiment_lists_exactly_its_rows_of_the_table() {
        let table = targets::table().unwrap();
        let names: BTreeSet<&str> = all().iter().map(|e| e.name).collect();
        assert_eq!(names.len(), 24, "24 experiments");
        for name in table.experiments.keys() {
            assert!(names.contains(name.as_str()), "targets.yaml has rows for {name}, which is no experiment");
        }
        for e in all() {
            let listed: BTreeSet<&str> = e.figures.iter().copied().collect();
            assert_eq!(listed.len(), e.figures.len(), "{}: a key listed twice", e.name);
            let rows: BTreeSet<&str> = table.rows(e.name).iter().map(|r| r.key.as_str()).collect();
            assert_eq!(listed, rows, "{}: the figures it records vs its rows of targets.yaml", e.name);
        }
    }

    #[test]
    fn the_code_records_every_listed_key_and_no_other() {
        for (module, src, experiments) in SOURCES {
            let listed: BTreeSet<&str> = experiments.iter().flat_map(|e| e.figures.iter().copied()).collect();
            let mut used: BTreeSet<&str> = literals_after(src, ".record(").into_iter().collect();
            used.extend(literals_after(src, ".record_with("));
            assert_eq!(used, listed, "{module}.rs: keys recorded in the code vs the experiments' figure lists");
            let results: BTreeSet<&str> = literals_after(src, "Results::new(").into_iter().collect();
            let names: BTreeSet<&str> = experiments.iter().map(|e| e.name).collect();
            assert_eq!(results, names, "{module}.rs: Results::new names vs its experiments (rows are looked up by it)");
            assert!(
                !src.contains(concat!("r.check", "(")) && !src.contains(concat!("r.figure", "(")),
                "{module}.rs writes a figure around the table"
            );
        }
    }

    #[test]
    fn every_row_has_a_real_source_and_the_papers_numbers_where_given() {
        let table = targets::table().unwrap();
        let rows: Vec<&targets::Row> = table.experiments.values().flatten().collect();
        assert!(rows.len() >= 150, "{} rows", rows.len());
        // The issue-15 list of paper values must be in the table, not only in figure names.
        let paper = |exp: &str, key: &str| table.row(exp, key).ok().and_then(|r| r.paper.clone());
        assert_eq!(paper("sea_output_impedance", "stick_peak_torque"), Some(targets::Paper::One(0.7)));
        assert_eq!(paper("sea_output_impedance", "impedance_reduction_min"), Some(targets::Paper::One(10.0)));
        assert!(
            matches!(paper("sea_identification", "zeta_fit"), Some(targets::Paper::By(m)) if m["high"] == 0.67 && m["medium"] == 0.47 && m["low"] == 0.40)
        );
        assert!(matches!(paper("sea_identification", "zeta_stick"), Some(targets::Paper::By(m)) if m["1"] == 0.49 && m["2"] == 0.36));
        let md = targets_markdown().unwrap();
        assert!(md.contains("## sea_identification") && md.contains("seed 003 Table 2"), "{md}");
    }
}
