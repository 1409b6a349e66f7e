//! `supertwist`: argument parsing, and nothing else.

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use supertwist_lab::folder::{Destination, Kind, Origin, default_folder};
use supertwist_lab::{
    BUILTINS, LabError, Scenario, apply_overrides, build, output, parse_scenario,
    runner::run_all_with, sensitivity, table,
};

#[derive(Parser, Debug)]
#[command(
    name = "supertwist",
    version,
    about = "Super-twisting and RBF-network sliding-mode control of a flexible-joint robot: the paper's experiment, and yours"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Runs the paper's experiment: `run` on a built-in scenario (default `paper`).
    Paper {
        /// Which built-in scenario (`supertwist scenarios` lists them).
        #[arg(long, default_value = "paper")]
        scenario: String,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Runs a scenario file and writes metrics.json, CSVs and the scenario into --out.
    Run {
        /// The scenario (TOML), or a built-in name such as `nominal`.
        file: PathBuf,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Validates a scenario file without running it.
    Check {
        /// The scenario (TOML), or a built-in name such as `paper`.
        file: PathBuf,
        /// Overrides one value by its key path, e.g. `joints[0].controllers[1].lambda2=90`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Lists the built-in scenarios.
    Scenarios,
    /// Runs a robustness study: many randomized runs of a scenario's `[study]`.
    Study {
        /// The scenario (TOML), or a built-in name such as `paper-robustness`.
        file: PathBuf,
        /// Number of runs (default: the file's `study.runs`).
        #[arg(long)]
        runs: Option<u64>,
        /// Seed (default: the file's `study.seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads (0: every core; at most 1024).
        #[arg(long, default_value_t = 0, value_parser = jobs_in_range)]
        jobs: usize,
        /// Run only shard I of K (runs I, I+K, I+2K, …), e.g. `--shard 0/4`.
        #[arg(long, value_name = "I/K")]
        shard: Option<String>,
        /// The 32 corners of the variation box instead of random draws.
        #[arg(long)]
        vertices: bool,
        /// Continue a stopped study in --out without redoing its finished runs.
        #[arg(long)]
        resume: bool,
        /// Run one by one instead of four at a time in SIMD lanes (the same numbers; slower).
        #[arg(long)]
        no_lanes: bool,
        /// Output directory (default: out/<scenario>-study, with `-set-…` after --set).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace a study in --out made from another scenario (never anything else).
        #[arg(long)]
        force: bool,
        /// Overrides one value by its key path.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Tunes the gains named in a scenario's `[tune]` section (CMA-ES, same budget for each).
    Tune {
        /// The scenario (TOML), or a built-in name such as `paper-fair`.
        file: PathBuf,
        /// Continue a stopped tune in --out without redoing its evaluations.
        #[arg(long)]
        resume: bool,
        #[command(flatten)]
        args: TuneArgs,
    },
    /// Tunes every controller of a scenario, then studies tuned against given gains.
    Compare {
        /// The scenario (TOML), or a built-in name such as `paper-fair`.
        file: PathBuf,
        /// Runs of the study (default: the file's `study.runs`).
        #[arg(long)]
        runs: Option<u64>,
        #[command(flatten)]
        args: TuneArgs,
    },
    /// Joins the shard directories of one study into the result of the unsplit study.
    Merge {
        /// The shard directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out/merged")]
        out: PathBuf,
        /// Replace a study in --out made from other shards (never anything else).
        #[arg(long)]
        force: bool,
    },
    /// Holds the simulator against sliding-mode theory: prints a table, writes a report.
    Verify {
        /// Output directory.
        #[arg(long, default_value = "out/verify")]
        out: PathBuf,
        /// Worker threads (0: every core; at most 1024).
        #[arg(long, default_value_t = 0, value_parser = jobs_in_range)]
        jobs: usize,
        /// Shorter runs (what the tests use).
        #[arg(long)]
        quick: bool,
    },
    /// Makes the figures and the report of an output directory again, without simulating.
    Report {
        /// A directory written by `paper`, `run` or `study`.
        dir: PathBuf,
    },
}

#[derive(Args, Debug)]
struct TuneArgs {
    /// Evaluations per tuned controller and joint (default: the file's `tune.budget`, or 200;
    /// 1 evaluates the file's own values only).
    #[arg(long)]
    budget: Option<u64>,
    /// Seed of the optimizer and the tuning plants (default: the file's `tune.seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (0: every core; at most 1024); the result does not depend on it.
    #[arg(long, default_value_t = 0, value_parser = jobs_in_range)]
    jobs: usize,
    /// Output directory (default: out/<scenario>-tune or out/<scenario>-compare, with
    /// `-set-…` after --set).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace a result of the same kind in --out made from another scenario (never anything
    /// else).
    #[arg(long)]
    force: bool,
    /// Overrides one value by its key path.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Output directory (default: out/<scenario name>, `-metrics` after it with
    /// --metrics-only, and `-set-…` after --set).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overrides one value by its key path, e.g. `joints[0].controllers[1].lambda2=90`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Replace a result of the same kind in --out made from another scenario (never anything
    /// else).
    #[arg(long)]
    force: bool,
    /// Worker threads (0: every core; at most 1024).
    #[arg(long, default_value_t = 0, value_parser = jobs_in_range)]
    jobs: usize,
    /// Write metrics.json (and the scenario) only: no CSVs, figures, sensitivity or report.
    #[arg(long)]
    metrics_only: bool,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("supertwist: {e}");
            match e.downcast_ref::<LabError>() {
                Some(l) if l.is_usage() => ExitCode::from(2),
                _ => ExitCode::from(1),
            }
        }
    }
}

/// Whether `--jobs` is in range (0 means every core).
fn jobs_in_range(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number (0 for every core, at most 1024)"))?;
    if n > 1024 {
        return Err(format!(
            "{n} is more than 1024 threads (0 means every core)"
        ));
    }
    Ok(n)
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Paper { scenario, run } => {
            if !BUILTINS.iter().any(|b| b.name == scenario) {
                let names: Vec<_> = BUILTINS.iter().map(|b| b.name).collect();
                return Err(LabError::Invalid {
                    origin: "--scenario".into(),
                    path: scenario,
                    message: format!("no such built-in scenario (allowed: {})", names.join(", ")),
                }
                .into());
            }
            execute(Source::builtin(&scenario, &run.sets)?, run)
        }
        Command::Run { file, run } => execute(Source::open(&file, &run.sets)?, run),
        Command::Check { file, sets } => {
            let src = Source::open(&file, &sets)?;
            let origin = &src.origin;
            let jobs = build(&src.spec, origin, 0, &[])?;
            supertwist_lab::runner::check_memory(&jobs, false, origin)?;
            let samples = jobs.first().map_or(0, |j| j.setup.samples);
            let mut sections = String::new();
            if src.spec.study.is_some() {
                let st = supertwist_lab::study::Study::new(&src.spec, origin, None, None, false)?;
                sections += &format!("; [study] of {} runs", st.runs);
            }
            if src.spec.tune.is_some() {
                let t = supertwist_lab::tune::Tune::new(&src.spec, origin, None, None)?;
                sections += &format!(
                    "; [tune] of {} controller(s), {} evaluations each",
                    t.targets.len(),
                    t.budget
                );
            }
            println!(
                "{}: ok: scenario '{}', {} joint(s), {} run(s) of {samples} samples, about {} of memory with figures{sections}",
                src.shown,
                src.spec.name,
                src.spec.joints.len(),
                jobs.len(),
                supertwist_lab::runner::format_bytes(supertwist_lab::runner::memory_estimate(
                    &jobs, true
                )),
            );
            Ok(())
        }
        Command::Verify { out, jobs, quick } => {
            use supertwist_lab::verify;
            let dest = Destination::claim(&out, Origin::new(Kind::Verify, "", &[]), false)?;
            let effort = if quick {
                verify::Effort::Quick
            } else {
                verify::Effort::Full
            };
            let checks = verify::run_checks(effort, jobs)?;
            verify::write(dest, &checks)?;
            print!("{}", verify::table(&checks));
            println!("wrote {}", out.join("report.html").display());
            let failed = checks
                .iter()
                .filter(|c| c.status == verify::Status::Fail)
                .count();
            if failed > 0 {
                anyhow::bail!("{failed} check(s) failed");
            }
            Ok(())
        }
        Command::Report { dir } => {
            supertwist_lab::report::remake(&dir, 0)?;
            let shown = ["report.html", "summary.md"]
                .iter()
                .map(|f| dir.join(f))
                .find(|p| p.is_file())
                .unwrap_or_else(|| dir.join("report.html"));
            println!("wrote {}", shown.display());
            Ok(())
        }
        Command::Study {
            file,
            runs,
            seed,
            jobs,
            shard,
            vertices,
            resume,
            no_lanes,
            out,
            force,
            sets,
        } => study(
            file, runs, seed, jobs, shard, vertices, resume, no_lanes, out, force, sets,
        ),
        Command::Tune { file, resume, args } => tune(file, resume, args),
        Command::Compare { file, runs, args } => compare(file, args, runs),
        Command::Merge { dirs, out, force } => {
            let dirs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
            let (meta, rows) = supertwist_lab::study::merge(&dirs)?;
            let origin = Origin::new(Kind::Study, format!("merge:{}", meta.fingerprint), &[]);
            let dest = Destination::claim(&out, origin, force)?;
            let n = meta.completed.len();
            supertwist_lab::study::write(dest, meta, &rows)?;
            println!(
                "merged {} shard(s), {n} runs: wrote {}",
                dirs.len(),
                out.join("summary.md").display()
            );
            Ok(())
        }
        Command::Scenarios => {
            for b in BUILTINS {
                let spec = parse_scenario(b.toml, b.name)?;
                println!("{:<28} {}", b.name, spec.description);
            }
            Ok(())
        }
    }
}

/// A scenario as the command line names it: a file, or a built-in scenario by name when no
/// such file exists, with the `--set` overrides applied.
struct Source {
    /// The TOML text, overrides applied.
    text: String,
    /// How errors name it (`scenarios/paper.toml` for a built-in): also what relative paths
    /// inside it are resolved against.
    origin: String,
    /// The same, saying so after `--set` (line numbers are those of the rewritten file).
    shown: String,
    /// What made a result, for its folder's stamp.
    key: String,
    /// The overrides.
    sets: Vec<String>,
    spec: Scenario,
}

impl Source {
    fn builtin(name: &str, sets: &[String]) -> Result<Self, LabError> {
        let b = BUILTINS
            .iter()
            .find(|b| b.name == name)
            .expect("callers check the name");
        Self::new(
            b.toml.to_string(),
            format!("scenarios/{}.toml", b.name),
            format!("builtin:{}", b.name),
            sets,
        )
    }

    fn open(file: &Path, sets: &[String]) -> Result<Self, LabError> {
        let name = file.to_string_lossy();
        if !file.exists() && BUILTINS.iter().any(|b| b.name == name) {
            return Self::builtin(&name, sets);
        }
        let origin = file.display().to_string();
        let text = read_scenario(file)?;
        let key = std::fs::canonicalize(file).map_or(origin.clone(), |p| p.display().to_string());
        Self::new(text, origin, key, sets)
    }

    fn new(text: String, origin: String, key: String, sets: &[String]) -> Result<Self, LabError> {
        let shown = if sets.is_empty() {
            origin.clone()
        } else {
            format!("{origin} (with --set)")
        };
        let text = apply_overrides(&text, &shown, sets)?;
        let spec = parse_scenario(&text, &shown)?;
        Ok(Source {
            text,
            origin,
            shown,
            key,
            sets: sets.to_vec(),
            spec,
        })
    }

    /// The stamp's origin of a result of `kind` made from this scenario.
    fn made(&self, kind: Kind) -> Origin {
        Origin::new(kind, self.key.clone(), &self.sets)
    }

    /// `--out`, or the default folder of a result of this scenario.
    fn out(&self, out: Option<PathBuf>, suffix: &str) -> PathBuf {
        out.unwrap_or_else(|| default_folder(&self.spec.name, suffix, &self.sets))
    }
}

/// Reads a scenario file: a regular file of valid UTF-8 (a FIFO or a device would block or
/// never end), with the position of the first invalid byte.
fn read_scenario(file: &Path) -> Result<String, LabError> {
    let bad = |message: String| LabError::Parse {
        origin: file.display().to_string(),
        message,
    };
    let meta =
        std::fs::metadata(file).map_err(|e| bad(format!("cannot read the scenario: {e}")))?;
    if !meta.is_file() {
        return Err(bad(
            "is not a regular file: a scenario is a TOML file (a folder, FIFO or device is not read)"
                .into(),
        ));
    }
    if meta.len() > 64 << 20 {
        return Err(bad(format!(
            "is {} bytes long; a scenario file is at most 64 MiB",
            meta.len()
        )));
    }
    let bytes = std::fs::read(file).map_err(|e| bad(format!("cannot read the scenario: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let text = &e.as_bytes()[..at];
        let line = text.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = at - text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1) + 1;
        bad(format!(
            "is not valid UTF-8: invalid byte 0x{:02x} at line {line}, column {column}",
            e.as_bytes()[at]
        ))
    })
}

/// A progress bar on a terminal; nothing in CI or a pipe.
fn progress(len: usize) -> ProgressBar {
    let quiet = std::env::var_os("CI").is_some() || !std::io::stderr().is_terminal();
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:<12} [{bar:40}] {pos}/{len} runs, {elapsed}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

fn execute(src: Source, args: RunArgs) -> anyhow::Result<()> {
    let full = !args.metrics_only;
    let jobs = build(&src.spec, &src.origin, 0, &[])?;
    supertwist_lab::runner::check_memory(&jobs, full, &src.shown)?;
    let (kind, suffix) = if full {
        (Kind::Run, "")
    } else {
        (Kind::Metrics, "-metrics")
    };
    let out = src.out(args.out, suffix);
    if full {
        check_disk(&jobs, &out, &src.shown)?;
    }
    let dest = Destination::claim(&out, src.made(kind), args.force)?;
    let plan = if full && sensitivity::is_paper_shaped(&src.spec) {
        sensitivity::plan(&src.spec, &src.origin)?
    } else {
        vec![]
    };
    let bar = progress(jobs.len() + sensitivity::count(&plan));
    bar.set_message("simulating");
    let results = run_all_with(&jobs, full, args.jobs, &|| bar.inc(1));
    let sens = (!plan.is_empty()).then(|| {
        bar.set_message("sensitivity");
        sensitivity::run(plan, args.jobs, &|| bar.inc(1))
    });
    bar.set_message("figures");
    dest.write(|tmp| {
        output::write_results(tmp, &src.spec, &results)?;
        if let Some(s) = &sens {
            let path = tmp.join("sensitivity.json");
            let json = serde_json::to_string_pretty(s).expect("sweeps serialize");
            std::fs::write(&path, json + "\n").map_err(|source| LabError::Io { path, source })?;
        }
        if full {
            supertwist_lab::report::write_report(tmp, args.jobs)?;
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    print!("{}", table::metrics_table(&results));
    if full {
        println!("wrote {}", out.join("report.html").display());
    } else {
        println!("wrote {}", out.join("metrics.json").display());
    }
    Ok(())
}

/// Refuses, before anything runs, CSVs that would not fit on the destination's file system, and
/// says how much a large output will take.
fn check_disk(jobs: &[supertwist_lab::Job], out: &Path, origin: &str) -> Result<(), LabError> {
    use supertwist_lab::runner::{format_bytes, output_estimate};
    let need = output_estimate(jobs);
    let free = free_space(out);
    if free.is_some_and(|free| need > free) {
        return Err(LabError::Invalid {
            origin: origin.to_string(),
            path: "duration".into(),
            message: format!(
                "the trajectories of {} run(s) would take about {} on disk, and {} has {} free; \
                 shorten `duration`, lengthen `ts`, or pass --metrics-only (no CSVs)",
                jobs.len(),
                format_bytes(need),
                out.display(),
                format_bytes(free.unwrap_or(0))
            ),
        });
    }
    if need > 1_000_000_000 {
        eprintln!(
            "supertwist: writing about {} of trajectories into {}",
            format_bytes(need),
            out.display()
        );
    }
    Ok(())
}

/// Free bytes on the file system that will hold `path` (its nearest existing ancestor).
#[cfg(unix)]
fn free_space(path: &Path) -> Option<u64> {
    let abs = std::path::absolute(path).ok()?;
    let existing = abs.ancestors().find(|p| p.exists())?;
    let st = nix::sys::statvfs::statvfs(existing).ok()?;
    Some(st.blocks_available() as u64 * st.fragment_size() as u64)
}

#[cfg(not(unix))]
fn free_space(_: &Path) -> Option<u64> {
    None
}

fn parse_shard(s: &str) -> Result<(u64, u64), LabError> {
    let bad = |m: &str| LabError::Invalid {
        origin: "--shard".into(),
        path: s.to_string(),
        message: m.to_string(),
    };
    let (i, k) = s
        .split_once('/')
        .ok_or_else(|| bad("expected I/K, e.g. 0/4"))?;
    let (i, k): (u64, u64) = (
        i.trim()
            .parse()
            .map_err(|_| bad("I must be a whole number"))?,
        k.trim()
            .parse()
            .map_err(|_| bad("K must be a whole number"))?,
    );
    if k == 0 || i >= k {
        return Err(bad("needs 0 <= I < K"));
    }
    Ok((i, k))
}

/// The progress bar of runs or evaluations with rate and ETA.
fn rate_bar(len: usize, what: &str) -> ProgressBar {
    let bar = progress(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {{msg:<10}} [{{bar:40}}] {{pos}}/{{len}} {what}, {{per_sec}}, ETA {{eta}}"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

fn tune(file: PathBuf, resume: bool, args: TuneArgs) -> anyhow::Result<()> {
    use supertwist_lab::tune::{self, Tune};
    let src = Source::open(&file, &args.sets)?;
    let (text, origin, spec) = (&src.text, &src.origin, &src.spec);
    let t = Tune::new(spec, origin, args.budget, args.seed)?;
    let out = src.out(args.out.clone(), "-tune");
    let dest = Destination::claim(&out, src.made(Kind::Tune), args.force)?;
    let recorded = if resume && out.join(tune::TUNE_MARKER).is_file() {
        tune::read_history(&out, &t)?
    } else {
        vec![]
    };
    let stop = stop_on_signals();
    let bar = rate_bar(t.targets.len() * t.budget as usize, "evaluations");
    bar.set_message("tuning");
    let started = std::time::Instant::now();
    let result = t.run_with(
        args.jobs,
        &|| bar.inc(1),
        &|| stop.load(Ordering::SeqCst),
        &recorded,
    )?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    tune::write(dest, spec, text, origin, &result)?;
    let evaluations = result.evaluations();
    if !result.complete {
        println!(
            "stopped after {evaluations} of {} evaluations; `--resume --out {}` continues",
            t.targets.len() as u64 * t.budget,
            out.display()
        );
        return Ok(());
    }
    print_tune(&result);
    println!(
        "{evaluations} evaluations of {} plant(s) in {elapsed:.1} s: wrote {}",
        result.plants,
        out.join("best.toml").display()
    );
    Ok(())
}

/// A flag that Ctrl-C, `SIGTERM` (what Slurm sends at a time limit) and `SIGHUP` raise, so
/// that a long command stops after the work under way and writes what it finished.
fn stop_on_signals() -> std::sync::Arc<AtomicBool> {
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // A second signal while stopping is ignored: the finished work is being written.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    stop
}

fn print_tune(result: &supertwist_lab::tune::TuneResult) {
    for t in &result.targets {
        let params: Vec<String> = t
            .target
            .params
            .iter()
            .zip(&t.best().values)
            .map(|(p, v)| format!("{} {}", p.key, table::format_value(*v)))
            .collect();
        println!(
            "joint {} {:<10} cost {} -> {}  ({})",
            t.target.joint,
            t.target.label,
            table::format_value(t.start().cost),
            table::format_value(t.best().cost),
            params.join(", ")
        );
    }
}

fn compare(file: PathBuf, args: TuneArgs, runs: Option<u64>) -> anyhow::Result<()> {
    use supertwist_lab::{compare, study, tune, tune::Tune};
    let src = Source::open(&file, &args.sets)?;
    let (text, origin, spec) = (&src.text, &src.origin, &src.spec);
    let t = Tune::new(spec, origin, args.budget, args.seed)?;
    let out = src.out(args.out.clone(), "-compare");
    let dest = Destination::claim(&out, src.made(Kind::Compare), args.force)?;
    let baseline = spec
        .tune
        .as_ref()
        .and_then(|t| t.baseline.clone())
        .unwrap_or_else(|| "given".into());
    // Check the study before spending the tune's time.
    let probe = compare::study_of(spec, origin, runs, None)?;
    let started = std::time::Instant::now();
    let bar = rate_bar(t.targets.len() * t.budget as usize, "evaluations");
    bar.set_message("tuning");
    let result = t.run(args.jobs, &|| bar.inc(1));
    bar.finish_and_clear();
    print_tune(&result);
    let tuned_text = tune::tuned_scenario(text, origin, &result)?;
    let tuned = parse_scenario(&tuned_text, &format!("{origin} (tuned)"))?;
    let both = compare::combined(spec, &tuned, &result, &baseline);
    let st = compare::study_of(&both, origin, Some(probe.runs), None)?;
    let bar = rate_bar(st.runs as usize, "runs");
    bar.set_message("study");
    let all = study::shard_runs(st.runs, None);
    let rows = st.execute(&all, args.jobs, &|| bar.inc(1), &|| false);
    bar.finish_and_clear();
    let meta = st.meta(all, None);
    let summary = study::summarize(meta.clone(), &rows);
    let comparison = compare::compare(&result, spec, &baseline, &meta, &rows);
    let jobs = build(&tuned, origin, 0, &[])?;
    let results = run_all_with(&jobs, true, args.jobs, &|| {});
    dest.write(|tmp| {
        let dir = tmp.join("tune");
        std::fs::create_dir_all(&dir).map_err(|source| LabError::Io {
            path: dir.clone(),
            source,
        })?;
        tune::write_into(&dir, spec, text, origin, &result)?;
        let dir = tmp.join("study");
        std::fs::create_dir_all(&dir).map_err(|source| LabError::Io {
            path: dir.clone(),
            source,
        })?;
        study::write_into(&dir, meta, &rows)?;
        let dir = tmp.join("tuned-run");
        std::fs::create_dir_all(&dir).map_err(|source| LabError::Io {
            path: dir.clone(),
            source,
        })?;
        output::write_results(&dir, &tuned, &results)?;
        supertwist_lab::report::write_report(&dir, args.jobs)?;
        compare::write_into(tmp, &comparison, &result, &summary, &rows)
    })?;
    for v in comparison.verdicts.iter().filter(|v| v.metric == "cost") {
        let shown: Vec<&str> = v
            .against
            .iter()
            .filter(|a| a.3)
            .map(|a| a.0.as_str())
            .collect();
        println!(
            "joint {}: lowest mean cost, tuned {}{}",
            v.joint,
            v.lowest,
            if shown.is_empty() {
                String::from(" (not told apart from the others)")
            } else {
                format!(" (lower than {} at 95 %)", shown.join(", "))
            }
        );
    }
    println!(
        "{} runs of {} versions in {:.1} s in all: wrote {}",
        st.runs,
        both.joints
            .iter()
            .map(|j| j.controllers.len())
            .sum::<usize>(),
        started.elapsed().as_secs_f64(),
        out.join("report.html").display()
    );
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn study(
    file: PathBuf,
    runs: Option<u64>,
    seed: Option<u64>,
    jobs: usize,
    shard: Option<String>,
    vertices: bool,
    resume: bool,
    no_lanes: bool,
    out: Option<PathBuf>,
    force: bool,
    sets: Vec<String>,
) -> anyhow::Result<()> {
    use supertwist_lab::study::{self, Study};
    let shard = shard.as_deref().map(parse_shard).transpose()?;
    let src = Source::open(&file, &sets)?;
    let mut st = Study::new(&src.spec, &src.origin, runs, seed, vertices)?;
    st.batched = !no_lanes;
    let out = src.out(out, "-study");
    let dest = Destination::claim(&out, src.made(Kind::Study), force)?;
    let (mut rows, todo) = if resume {
        study::pending(&out, &st, shard)?
    } else {
        (vec![], study::shard_runs(st.runs, shard))
    };
    let stop = stop_on_signals();
    let bar = progress(todo.len());
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:40}] {pos}/{len} runs, {per_sec}, ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let new = st.execute(&todo, jobs, &|| bar.inc(1), &|| stop.load(Ordering::SeqCst));
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let mut ran: Vec<u64> = new.iter().map(|r| r.run).collect();
    ran.dedup();
    let ran = ran.len();
    rows.extend(new);
    rows.sort_by_key(|r| r.run);
    let mut completed: Vec<u64> = rows.iter().map(|r| r.run).collect();
    completed.dedup();
    let finished_now = completed.len();
    let meta = st.meta(completed, shard);
    let summary = study::write(dest, meta, &rows)?;
    for g in &summary.groups {
        let mse = g
            .metrics
            .iter()
            .find(|(k, _)| k == "mse")
            .and_then(|(_, s)| s.clone());
        println!(
            "joint {} {:<18} runs {:>6}  diverged {:>4}  mse mean {}  median {}",
            g.joint,
            g.label,
            g.runs,
            g.diverged.len(),
            mse.as_ref()
                .map_or("—".into(), |s| table::format_value(s.mean)),
            mse.as_ref()
                .map_or("—".into(), |s| table::format_value(s.median)),
        );
    }
    let expected = study::shard_runs(st.runs, shard).len();
    if finished_now < expected {
        println!(
            "stopped after {finished_now} of {expected} runs; `--resume --out {}` continues",
            out.display()
        );
    }
    println!(
        "{ran} runs in {elapsed:.2} s ({:.0} runs/s): wrote {}",
        ran as f64 / elapsed.max(1e-9),
        out.join("summary.md").display()
    );
    Ok(())
}
