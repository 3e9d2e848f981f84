//! `tendon gap --model M --measured CSV|BAG --out DIR`: the gap workflow of issue 8 (library:
//! `tendon-gap`). Writes report.json, report.md (+ PNG plots) and model.augmented.yaml.
//!
//! Exit codes: 0 done (whether or not an effect was found); 2 bad input (model, record, paths),
//! named on stderr; 1 the workflow failed after reading its inputs.

use std::path::PathBuf;
use std::process::ExitCode;

use tendon_gap::{GapError, Options};

/// `tendon gap`.
#[derive(Debug, clap::Args)]
pub struct GapArgs {
    /// Model file (e.g. sim-plant/models/sea_bench.yaml).
    #[arg(long)]
    pub model: PathBuf,
    /// Measured record: a CSV (header, `time` first, SI units) or a Tendon bag (folder or .mcap).
    #[arg(long)]
    pub measured: PathBuf,
    /// Output folder (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Most effects to add (greedy forward selection).
    #[arg(long, default_value_t = 3)]
    pub max_effects: usize,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// Run `tendon gap`.
pub fn run(args: &GapArgs) -> ExitCode {
    let opts = Options { max_effects: args.max_effects, threads: args.threads, ..Options::default() };
    match tendon_gap::run(&args.model, &args.measured, &args.out, &opts) {
        Ok(rep) => {
            println!("model: {}", rep.model);
            println!("measured: {} ({} samples, {:.1} s)", rep.measured, rep.samples, rep.duration_s);
            for (o, b) in &rep.gap_before.nrmse {
                println!(
                    "gap {o}: NRMSE {b:.4} -> {:.4}, VAF {:.2} % -> {:.2} %",
                    rep.gap_after.nrmse.get(o).copied().unwrap_or(f64::NAN),
                    rep.gap_before.vaf_percent.get(o).copied().unwrap_or(f64::NAN),
                    rep.gap_after.vaf_percent.get(o).copied().unwrap_or(f64::NAN),
                );
            }
            if rep.found.is_empty() {
                println!("found: [] ({})", rep.stop_reason);
            }
            for f in &rep.found {
                let ps: Vec<String> = f.params.iter().map(|(k, v)| format!("{k}={v:.5e}")).collect();
                println!(
                    "found: {} on {} ({}), held-out improvement {:.1} %",
                    f.effect,
                    f.acts_on,
                    ps.join(", "),
                    f.heldout_improvement_percent
                );
            }
            println!("report: {}", args.out.join("report.md").display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("tendon gap: {e}");
            match e {
                GapError::Internal { .. } => ExitCode::from(1),
                _ => ExitCode::from(2),
            }
        }
    }
}
