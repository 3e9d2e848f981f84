//! The targets table, `targets.yaml` (compiled in): for every figure each experiment writes, its name,
//! unit, target, tolerance and source — a paper's table, figure or equation, or `ours: <reason>` —
//! and, where the paper states one, the paper's own value. The experiment code names a row by its key
//! and passes the measured value (plus any numbers the name or a computed target needs); it holds no
//! target of its own. One table, so a reviewer reads every pass criterion in one place.
//!
//! A row:
//!
//! ```yaml
//! - key: omega_e_fit                     # what the code calls it
//!   figure: "ω_e fitted, {spring}-compliance spring vs sqrt(c_tot/M) = {omega_model:.1} rad/s"
//!   unit: rad/s
//!   kind: within_rel                     # at_least at_most between within within_rel above below flag reported
//!   target: "{omega_model}"              # a number, [lo, hi] (between), or "{arg}": computed by the run
//!   tolerance: 0.10                      # within: absolute; within_rel: a fraction of the target
//!   source: "seed 003 eq. (4): ..."      # or "ours: <reason>"
//!   paper: 54.4                          # optional: the paper's value (a number, or per value of `paper_by`)
//! ```
//!
//! `{name}` / `{name:.N}` in `figure`, `describe` and `target` are filled from the run's arguments
//! ([`Arg`]); a missing or an unused argument is an error, so code and table cannot drift silently.
//! `describe` replaces the standard target text (`>= 20 Hz`) where results.json has always shown
//! another (`> 1 at 1 kHz`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Context as _};
use serde::Deserialize;
use tendon_report::{Results, Target};

/// The table file, compiled in.
pub const TABLE_YAML: &str = include_str!("../targets.yaml");

/// How a figure is judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// `v ≥ target`
    AtLeast,
    /// `v ≤ target`
    AtMost,
    /// `lo ≤ v ≤ hi`, target `[lo, hi]`
    Between,
    /// `|v − target| ≤ tolerance`
    Within,
    /// `|v − target| ≤ tolerance·|target|`
    WithinRel,
    /// `v > target`
    Above,
    /// `v < target`
    Below,
    /// A yes/no property: holds when `v = 1`.
    Flag,
    /// No criterion: shown for comparison; holds when finite.
    Reported,
}

/// A target number: written in the table, or computed by the run (`"{arg}"`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Bound {
    Num(f64),
    Arg(String),
}

/// `target:` of a row: one bound, or `[lo, hi]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum TargetSpec {
    One(Bound),
    Range(Bound, Bound),
}

/// `paper:` of a row: one value, or one per value of the argument `paper_by`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Paper {
    One(f64),
    By(BTreeMap<String, f64>),
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Row {
    pub key: String,
    /// The figure's name in results.json (a template).
    pub figure: String,
    #[serde(default)]
    pub unit: String,
    pub kind: Kind,
    #[serde(default)]
    pub target: Option<TargetSpec>,
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// The target text in results.json, where it is not the standard one (a template).
    #[serde(default)]
    pub describe: Option<String>,
    /// A paper's table/figure/equation, or `ours: <reason>`.
    pub source: String,
    #[serde(default)]
    pub paper: Option<Paper>,
    /// The argument whose value picks the `paper` entry.
    #[serde(default)]
    pub paper_by: Option<String>,
}

/// A value the run supplies for a row: a number (for the name, or a computed target) or a text.
#[derive(Debug, Clone, PartialEq)]
pub enum Arg {
    Num(f64),
    Text(String),
}

impl From<f64> for Arg {
    fn from(v: f64) -> Self {
        Arg::Num(v)
    }
}
impl From<&str> for Arg {
    fn from(v: &str) -> Self {
        Arg::Text(v.to_string())
    }
}
impl From<String> for Arg {
    fn from(v: String) -> Self {
        Arg::Text(v)
    }
}
impl From<&String> for Arg {
    fn from(v: &String) -> Self {
        Arg::Text(v.clone())
    }
}

/// `args![name = value, ...]`: the arguments of [`Record::record_with`].
#[macro_export]
macro_rules! args {
    ($($k:ident = $v:expr),* $(,)?) => { &[$((stringify!($k), $crate::targets::Arg::from($v))),*] };
}

/// The whole table: experiment name → rows, in file order.
#[derive(Debug)]
pub struct Table {
    pub experiments: BTreeMap<String, Vec<Row>>,
}

impl Table {
    pub fn parse(text: &str) -> anyhow::Result<Table> {
        let experiments: BTreeMap<String, Vec<Row>> = serde_yaml_ng::from_str(text).context("targets.yaml")?;
        for (e, rows) in &experiments {
            let mut seen = std::collections::BTreeSet::new();
            for row in rows {
                if !seen.insert(row.key.as_str()) {
                    bail!("targets.yaml: {e}: key {} twice", row.key);
                }
                row.validate().with_context(|| format!("targets.yaml: {e}: {}", row.key))?;
            }
        }
        Ok(Table { experiments })
    }

    pub fn rows(&self, experiment: &str) -> &[Row] {
        self.experiments.get(experiment).map_or(&[], Vec::as_slice)
    }

    pub fn row(&self, experiment: &str, key: &str) -> anyhow::Result<&Row> {
        self.rows(experiment).iter().find(|r| r.key == key).ok_or_else(|| anyhow!("targets.yaml has no row {experiment}: {key}"))
    }
}

/// The compiled-in table (parsed once).
pub fn table() -> anyhow::Result<&'static Table> {
    static TABLE: OnceLock<Result<Table, String>> = OnceLock::new();
    TABLE.get_or_init(|| Table::parse(TABLE_YAML).map_err(|e| format!("{e:#}"))).as_ref().map_err(|e| anyhow!("{e}"))
}

/// `{name}` and `{name:.N}` placeholders of a template, in order.
fn placeholders(template: &str) -> anyhow::Result<Vec<(&str, Option<usize>)>> {
    let mut out = Vec::new();
    let mut rest = template;
    while let Some(i) = rest.find('{') {
        let after = &rest[i + 1..];
        let j = after.find('}').ok_or_else(|| anyhow!("unclosed '{{' in {template:?}"))?;
        let inner = &after[..j];
        let (name, prec) = match inner.split_once(":.") {
            Some((n, p)) => (n, Some(p.parse::<usize>().map_err(|_| anyhow!("bad precision {{{inner}}} in {template:?}"))?)),
            None => (inner, None),
        };
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            bail!("bad placeholder {{{inner}}} in {template:?}");
        }
        out.push((name, prec));
        rest = &after[j + 1..];
    }
    if rest.contains('}') || template.matches('}').count() != out.len() {
        bail!("stray '}}' in {template:?}");
    }
    Ok(out)
}

/// Every argument a row needs.
fn needed_args(row: &Row) -> anyhow::Result<Vec<String>> {
    let mut names: Vec<String> = placeholders(&row.figure)?.iter().map(|p| p.0.to_string()).collect();
    if let Some(d) = &row.describe {
        names.extend(placeholders(d)?.iter().map(|p| p.0.to_string()));
    }
    let bounds: Vec<&Bound> = match &row.target {
        Some(TargetSpec::One(b)) => vec![b],
        Some(TargetSpec::Range(a, b)) => vec![a, b],
        None => vec![],
    };
    for b in bounds {
        if let Bound::Arg(s) = b {
            let p = placeholders(s)?;
            if p.len() != 1 || p[0].1.is_some() || s != &format!("{{{}}}", p[0].0) {
                bail!("target {s:?} is neither a number nor one \"{{arg}}\"");
            }
            names.push(p[0].0.to_string());
        }
    }
    if let Some(b) = &row.paper_by {
        names.push(b.clone());
    }
    names.sort();
    names.dedup();
    Ok(names)
}

/// Fills a template.
fn fill(template: &str, args: &[(&str, Arg)]) -> anyhow::Result<String> {
    let mut out = String::new();
    let mut rest = template;
    while let Some(i) = rest.find('{') {
        out.push_str(&rest[..i]);
        let after = &rest[i + 1..];
        let j = after.find('}').ok_or_else(|| anyhow!("unclosed '{{' in {template:?}"))?;
        let inner = &after[..j];
        let (name, prec) = match inner.split_once(":.") {
            Some((n, p)) => (n, p.parse::<usize>().ok()),
            None => (inner, None),
        };
        let arg = args.iter().find(|a| a.0 == name).map(|a| &a.1).ok_or_else(|| anyhow!("no argument {name} for {template:?}"))?;
        match (arg, prec) {
            (Arg::Num(v), Some(p)) => write!(out, "{v:.p$}")?,
            (Arg::Num(v), None) => write!(out, "{v}")?,
            (Arg::Text(t), None) => out.push_str(t),
            (Arg::Text(t), Some(_)) => bail!("argument {name} = {t:?} is text, {template:?} wants a number"),
        }
        rest = &after[j + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn bound(b: &Bound, args: &[(&str, Arg)]) -> anyhow::Result<f64> {
    match b {
        Bound::Num(v) => Ok(*v),
        Bound::Arg(s) => {
            let name = s.trim_start_matches('{').trim_end_matches('}');
            match args.iter().find(|a| a.0 == name).map(|a| &a.1) {
                Some(Arg::Num(v)) => Ok(*v),
                Some(Arg::Text(t)) => bail!("target argument {name} = {t:?} is not a number"),
                None => bail!("no argument {name} for the target"),
            }
        }
    }
}

impl Row {
    /// The row is well formed: a target where the kind needs one (and only there), a tolerance for
    /// `within`/`within_rel`, a source that is a paper reference or `ours: <reason>`.
    pub fn validate(&self) -> anyhow::Result<()> {
        let t = &self.target;
        match self.kind {
            Kind::AtLeast | Kind::AtMost | Kind::Above | Kind::Below | Kind::Within | Kind::WithinRel => {
                if !matches!(t, Some(TargetSpec::One(_))) {
                    bail!("kind {:?} needs one target number or \"{{arg}}\"", self.kind);
                }
            }
            Kind::Between => {
                if !matches!(t, Some(TargetSpec::Range(..))) {
                    bail!("kind between needs target [lo, hi]");
                }
            }
            Kind::Flag | Kind::Reported => {
                if t.is_some() {
                    bail!("kind {:?} takes no target", self.kind);
                }
            }
        }
        match (self.kind, self.tolerance) {
            (Kind::Within | Kind::WithinRel, Some(tol)) if tol.is_finite() && tol >= 0.0 => {}
            (Kind::Within | Kind::WithinRel, _) => bail!("kind {:?} needs a tolerance >= 0", self.kind),
            (_, Some(_)) => bail!("only within/within_rel take a tolerance"),
            (_, None) => {}
        }
        let s = self.source.trim();
        let paper_ref = s.starts_with("seed ") && s.len() > "seed 000 ".len();
        let ours = s.strip_prefix("ours:").is_some_and(|r| r.trim().len() >= 10);
        if !(paper_ref || ours) {
            bail!("source {s:?} is neither a paper reference (\"seed NNN ...\") nor \"ours: <reason>\"");
        }
        match (&self.paper, &self.paper_by) {
            (Some(Paper::By(_)), None) => bail!("paper values per argument need paper_by"),
            (Some(Paper::One(_)) | None, Some(_)) => bail!("paper_by needs a map of paper values"),
            _ => {}
        }
        needed_args(self).map(|_| ())
    }

    /// The target as a reader of the table sees it (`≥ 20 Hz`, `{f_sat} ± 15 %`, `reported`).
    pub fn target_text(&self) -> String {
        if let Some(d) = &self.describe {
            return d.clone();
        }
        let b = |b: &Bound| match b {
            Bound::Num(v) => format!("{v}"),
            Bound::Arg(s) => s.clone(),
        };
        let one = match &self.target {
            Some(TargetSpec::One(x)) => b(x),
            Some(TargetSpec::Range(lo, hi)) => format!("[{}, {}]", b(lo), b(hi)),
            None => String::new(),
        };
        let tol = self.tolerance.unwrap_or(0.0);
        let u = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        match self.kind {
            Kind::AtLeast => format!("≥ {one}{u}"),
            Kind::AtMost => format!("≤ {one}{u}"),
            Kind::Above => format!("> {one}{u}"),
            Kind::Below => format!("< {one}{u}"),
            Kind::Between => format!("in {one}{u}"),
            Kind::Within => format!("{one} ± {tol}{u}"),
            Kind::WithinRel => format!("{one}{u} ± {}%", tol * 100.0),
            Kind::Flag => "true".to_string(),
            Kind::Reported => "reported".to_string(),
        }
    }

    /// The arguments this row needs from the run.
    pub fn args(&self) -> anyhow::Result<Vec<String>> {
        needed_args(self)
    }

    /// The paper's value for these arguments, if it states one.
    fn paper_value(&self, args: &[(&str, Arg)]) -> anyhow::Result<Option<f64>> {
        Ok(match (&self.paper, &self.paper_by) {
            (Some(Paper::One(v)), _) => Some(*v),
            (Some(Paper::By(m)), Some(by)) => {
                let key = fill(&format!("{{{by}}}"), args)?;
                m.get(&key).copied()
            }
            _ => None,
        })
    }

    /// Records `value` as this row's figure into `r`; returns whether it holds.
    pub fn record(&self, r: &mut Results, value: f64, args: &[(&str, Arg)]) -> anyhow::Result<bool> {
        let needed = needed_args(self)?;
        if let Some((extra, _)) = args.iter().find(|a| !needed.iter().any(|n| n == a.0)) {
            bail!("{}: argument {extra} is not used by the row", self.key);
        }
        let name = fill(&self.figure, args).with_context(|| self.key.clone())?;
        let describe = self.describe.as_deref().map(|d| fill(d, args)).transpose().with_context(|| self.key.clone())?;
        let one = |args: &[(&str, Arg)]| -> anyhow::Result<f64> {
            match &self.target {
                Some(TargetSpec::One(b)) => bound(b, args),
                _ => bail!("{}: no single target", self.key),
            }
        };
        let target = match self.kind {
            Kind::AtLeast => Some(Target::AtLeast(one(args)?)),
            Kind::AtMost => Some(Target::AtMost(one(args)?)),
            Kind::Between => match &self.target {
                Some(TargetSpec::Range(lo, hi)) => Some(Target::Between(bound(lo, args)?, bound(hi, args)?)),
                _ => bail!("{}: between needs [lo, hi]", self.key),
            },
            Kind::Within => Some(Target::Within { center: one(args)?, tol: self.tolerance.unwrap_or(0.0) }),
            Kind::WithinRel => Some(Target::WithinRel { center: one(args)?, rel: self.tolerance.unwrap_or(0.0) }),
            Kind::Flag => Some(Target::True),
            Kind::Above | Kind::Below | Kind::Reported => None,
        };
        let holds = match (target, describe) {
            (Some(t), None) => r.check(&name, value, &self.unit, t),
            (Some(t), Some(d)) => {
                let h = t.holds(value);
                r.figure(&name, value, &self.unit, &d, h);
                h
            }
            (None, d) => {
                let (h, default) = match self.kind {
                    Kind::Above => {
                        let x = one(args)?;
                        (value > x, format!("> {x}"))
                    }
                    Kind::Below => {
                        let x = one(args)?;
                        (value < x, format!("< {x}"))
                    }
                    _ => (true, "reported".to_string()),
                };
                r.figure(&name, value, &self.unit, &d.unwrap_or(default), h);
                h && value.is_finite()
            }
        };
        let paper = self.paper_value(args)?;
        if let Some(f) = r.figures.last_mut() {
            f.source = self.source.trim().to_string();
            f.paper = paper;
        }
        Ok(holds)
    }
}

/// Recording figures by their table key.
pub trait Record {
    /// Records the figure `key` of this experiment's table rows (`Results::experiment`) with `value`.
    fn record(&mut self, key: &str, value: f64) -> anyhow::Result<bool>;
    /// [`Record::record`] with the arguments the row's name or target need (`args![...]`).
    fn record_with(&mut self, key: &str, value: f64, args: &[(&str, Arg)]) -> anyhow::Result<bool>;
}

impl Record for Results {
    fn record(&mut self, key: &str, value: f64) -> anyhow::Result<bool> {
        self.record_with(key, value, &[])
    }

    fn record_with(&mut self, key: &str, value: f64, args: &[(&str, Arg)]) -> anyhow::Result<bool> {
        let row = table()?.row(&self.experiment, key)?;
        row.record(self, value, args)
    }
}

/// 1 for true, 0 for false: the value of a [`Kind::Flag`] figure.
pub fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn row(yaml: &str) -> Row {
        let r: Row = serde_yaml_ng::from_str(yaml).unwrap();
        r.validate().unwrap();
        r
    }

    #[test]
    fn templates_fill_like_format() {
        let a: &[(&str, Arg)] = args![spring = "medium", w = 54.4321, n = 37.0, rms = 1.0];
        assert_eq!(
            fill("ω_e {spring}, {w:.1} rad/s, {n} lines, RMS u {rms} V", a).unwrap(),
            format!("ω_e medium, {:.1} rad/s, {} lines, RMS u {} V", 54.4321, 37.0, 1.0)
        );
        assert_eq!(fill("{w}", a).unwrap(), format!("{}", 54.4321));
        assert!(fill("{missing}", a).is_err());
        assert!(fill("{spring:.2}", a).is_err());
        assert!(placeholders("a {b").is_err() && placeholders("a } b").is_err() && placeholders("{b c}").is_err());
    }

    #[test]
    fn a_row_records_the_same_figure_as_the_target_it_replaces() {
        let r1 = row("{key: k, figure: 'ω_e {spring} vs {m:.1}', unit: rad/s, kind: within_rel, target: '{m}', tolerance: 0.1, source: 'seed 003 eq. (4)'}");
        let mut a = Results::new("x");
        assert!(r1.record(&mut a, 50.0, args![spring = "low", m = 54.44]).unwrap());
        let mut b = Results::new("x");
        b.check("ω_e low vs 54.4", 50.0, "rad/s", Target::WithinRel { center: 54.44, rel: 0.1 });
        assert_eq!(
            (&a.figures[0].name, &a.figures[0].target, a.figures[0].holds),
            (&b.figures[0].name, &b.figures[0].target, b.figures[0].holds)
        );
        assert_eq!(a.figures[0].source, "seed 003 eq. (4)");
        // An argument the row does not use is refused (a typo in the code or the table).
        assert!(r1.record(&mut a, 50.0, args![spring = "low", m = 54.44, typo = 1.0]).is_err());
        assert!(r1.record(&mut a, 50.0, args![spring = "low"]).is_err());
    }

    #[test]
    fn strict_kinds_flags_and_reported_rows_decide_like_before() {
        let above = row("{key: s, figure: speed, unit: x real time, kind: above, target: 1, describe: '> 1 at 1 kHz', source: 'ours: faster than real time is the point of lockstep'}");
        let mut r = Results::new("x");
        assert!(above.record(&mut r, 1.5, &[]).unwrap());
        assert!(!above.record(&mut r, 1.0, &[]).unwrap());
        assert!(!above.record(&mut r, f64::NAN, &[]).unwrap());
        assert_eq!(r.figures[0].target, "> 1 at 1 kHz");
        let flag_row = row("{key: f, figure: stable, kind: flag, source: 'ours: a fall ends the experiment'}");
        assert!(flag_row.record(&mut r, flag(true), &[]).unwrap() && !flag_row.record(&mut r, flag(false), &[]).unwrap());
        assert_eq!(r.figures[3].target, "true");
        let rep = row(
            "{key: z, figure: 'ζ {spring}', kind: reported, source: 'seed 003 Table 2', paper: {high: 0.67, low: 0.40}, paper_by: spring}",
        );
        assert!(rep.record(&mut r, 0.9, args![spring = "high"]).unwrap());
        assert!(!rep.record(&mut r, f64::NAN, args![spring = "low"]).unwrap());
        assert_eq!((r.figures[5].target.as_str(), r.figures[5].paper, r.figures[6].paper), ("reported", Some(0.67), Some(0.40)));
        let hops =
            row("{key: h, figure: hops, unit: hops, kind: at_most, target: 5, describe: '<= 5', source: 'seed 001 §4.3: within 5 hops'}");
        assert!(hops.record(&mut r, 5.0, &[]).unwrap() && !hops.record(&mut r, f64::NAN, &[]).unwrap());
        assert_eq!(r.figures[7].target, "<= 5");
    }

    #[test]
    fn malformed_rows_are_refused() {
        for bad in [
            "{key: a, figure: x, kind: at_least, source: 'seed 003 Table 2'}",
            "{key: a, figure: x, kind: reported, target: 1, source: 'seed 003 Table 2'}",
            "{key: a, figure: x, kind: within, target: 1, source: 'seed 003 Table 2'}",
            "{key: a, figure: x, kind: at_least, target: 1, tolerance: 0.1, source: 'seed 003 Table 2'}",
            "{key: a, figure: x, kind: between, target: 1, source: 'seed 003 Table 2'}",
            "{key: a, figure: x, kind: at_most, target: 1, source: 'because'}",
            "{key: a, figure: x, kind: at_most, target: 1, source: 'ours:'}",
            "{key: a, figure: x, kind: at_most, target: 'x{m}', source: 'seed 003 Table 2'}",
            "{key: a, figure: x, kind: reported, source: 'seed 003 Table 2', paper: {a: 1}}",
        ] {
            let r: Row = serde_yaml_ng::from_str(bad).unwrap();
            assert!(r.validate().is_err(), "{bad}");
        }
    }
}
