//! `pneu-sim`: run the simulator's scenarios from the command line.
//!
//! ```text
//! pneu-sim list
//! pneu-sim show NAME
//! pneu-sim run [NAME|FILE.toml] [--out run.mcap] [--summary summary.json]
//!              [--set key.path=value ...] [--duration S] [--no-log]
//!              [--log-compression zstd|lz4|none]
//! ```
//!
//! Exit status: 0 done; 1 the run failed (the plant diverged, a file could
//! not be created or written: a missing permission, a read-only or full
//! disk); 2 bad input (unknown scenario, unknown key, wrong type,
//! out-of-range or non-finite value, bad option), in which case no file is
//! created; 130 interrupted (SIGINT or SIGTERM), with the log finished and
//! the summary written.
//!
//! Files left behind: a log that is there is a complete, indexed MCAP file.
//! The summary file is created (empty) once the scenario is validated and
//! before the run, so a summary path that cannot be written fails at once;
//! it is filled at the end, and removed if the run fails. A diverged run
//! keeps its log (up to the failing tick) and has no summary. A log that could not be written in full (an I/O error) is
//! removed, as is a summary that could not be written in full (only regular
//! files are removed: `--out /dev/full` leaves the device alone).

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use pneu_sim::config::Override;
use pneu_sim::log::{
    install_interrupt_handler, LogCompression, LogError, LogOptions, McapLogger, StopFlag,
};
use pneu_sim::scenario::builtin::{builtin, load_builtin, BUILTIN, DEFAULT_SCENARIO};
use pneu_sim::scenario::{
    case_log_path, run_cases, RunError, RunOptions, RunSummary, ScenarioConfig, Simulation,
};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Runs show a progress bar (on a terminal) from this many ticks on.
const PROGRESS_MIN_TICKS: u64 = 20_000;

#[derive(Parser, Debug)]
#[command(
    name = "pneu-sim",
    version,
    about = "Simulate pneumatic servo scenarios: RK4 plants, sensors, faults, controllers; MCAP logs and a metrics summary"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print the names of the built-in scenarios.
    List,
    /// Print a built-in scenario's full TOML.
    Show {
        /// The scenario's name (see `pneu-sim list`).
        name: String,
    },
    /// Run a scenario and print its metrics.
    Run(RunArgs),
}

#[derive(Args, Debug)]
struct RunArgs {
    /// A built-in scenario's name or a scenario file ending in .toml
    /// [default: the built-in default scenario].
    scenario: Option<String>,
    /// The MCAP log to write [default: <scenario name>.mcap].
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// The summary to write [default: <scenario name>.summary.json].
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
    /// Override a scenario key before validation; the value is TOML
    /// (`--set plant.mass_kg=1.5`, `--set 'faults[0].end_s=2.0'`). Repeatable.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    set: Vec<String>,
    /// Simulated time in seconds (overrides `duration_s`).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Write no MCAP log.
    #[arg(long)]
    no_log: bool,
    /// The compression of the log's chunks.
    #[arg(
        long,
        value_name = "C",
        default_value = "zstd",
        value_parser = PossibleValuesParser::new(LogCompression::NAMES)
            .map(|s| s.parse::<LogCompression>().unwrap_or_default()),
    )]
    log_compression: LogCompression,
}

/// A failure with its exit status.
struct Fail {
    status: u8,
    message: String,
}

fn bad_input(message: impl Into<String>) -> Fail {
    Fail {
        status: 2,
        message: message.into(),
    }
}

fn failed(message: impl Into<String>) -> Fail {
    Fail {
        status: 1,
        message: message.into(),
    }
}

/// `println!` that ends the process quietly when stdout has been closed
/// (`pneu-sim list | head`), instead of panicking on the broken pipe; any
/// other write error is reported with exit status 1.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout().lock(), $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
            eprintln!("pneu-sim: cannot write to stdout: {e}");
            std::process::exit(1);
        }
    }};
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::List => {
            for b in BUILTIN {
                let description = ScenarioConfig::from_toml(b.toml, &[])
                    .map(|c| c.description)
                    .unwrap_or_default();
                out!("{:<24} {description}", b.name);
            }
            Ok(0)
        }
        Command::Show { name } => match builtin(&name) {
            Some(b) => {
                out!("{}", b.toml.trim_end());
                Ok(0)
            }
            None => Err(bad_input(
                pneu_sim::scenario::ScenarioError::Unknown { name }.to_string(),
            )),
        },
        Command::Run(args) => run(args),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            eprintln!("pneu-sim: {}", f.message);
            ExitCode::from(f.status)
        }
    }
}

/// Reads the scenario (built-in or file) with the overrides applied.
fn load(args: &RunArgs) -> Result<ScenarioConfig, Fail> {
    let mut overrides = Vec::with_capacity(args.set.len() + 1);
    for text in &args.set {
        overrides.push(Override::parse(text).map_err(|e| bad_input(format!("--set {text}: {e}")))?);
    }
    if let Some(d) = args.duration {
        overrides.push(Override {
            key: "duration_s".into(),
            value: toml::Value::Float(d),
        });
    }
    let name = args.scenario.as_deref().unwrap_or(DEFAULT_SCENARIO);
    let is_file = name.ends_with(".toml") || (builtin(name).is_none() && Path::new(name).is_file());
    if is_file {
        let text = std::fs::read_to_string(name)
            .map_err(|e| bad_input(format!("cannot read the scenario file {name}: {e}")))?;
        ScenarioConfig::from_toml(&text, &overrides).map_err(|e| bad_input(format!("{name}: {e}")))
    } else {
        load_builtin(name, &overrides).map_err(|e| bad_input(format!("{name}: {e}")))
    }
}

/// Checks that a file can be created at `path`: its folder exists and it is
/// not a folder itself.
fn check_output(option: &str, path: &Path) -> Result<(), Fail> {
    if path.is_dir() {
        return Err(bad_input(format!(
            "{option} {}: is a folder",
            path.display()
        )));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent {
        if !dir.is_dir() {
            return Err(bad_input(format!(
                "{option} {}: the folder {} does not exist",
                path.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

/// Removes `path` if it is a regular file (not a device such as
/// `/dev/full`, a folder or a symbolic link); returns whether it did.
fn remove_incomplete(path: &Path) -> bool {
    let regular = std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file());
    regular && std::fs::remove_file(path).is_ok()
}

fn run(args: RunArgs) -> Result<u8, Fail> {
    // Everything is validated before any file is created.
    let config = load(&args)?;
    let cases = config
        .expand_cases()
        .map_err(|e| bad_input(format!("{}: {e}", config.name)))?;
    let multi = cases.len() > 1 || cases.first().is_some_and(|c| !c.0.is_empty());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.mcap", config.name)));
    let summary_path = args
        .summary
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.summary.json", config.name)));
    if !args.no_log {
        check_output("--out", &out)?;
        if out == summary_path {
            return Err(bad_input("--out and --summary name the same file"));
        }
    }
    check_output("--summary", &summary_path)?;
    // Every case is built (and so validated) before any file is created, so
    // that the summary file can be created before the run: a path where it
    // cannot be written fails now, not after a long run.
    for (name, c) in &cases {
        Simulation::new(c).map_err(|e| {
            let e = if name.is_empty() {
                e
            } else {
                e.prefixed(&format!("cases.{name}"))
            };
            bad_input(format!("{}: {e}", config.name))
        })?;
    }
    // A fault that starts after the last tick never acts (valid, since
    // `--duration` may shorten a scenario, but worth saying).
    for (name, c) in &cases {
        let last_tick_s = c.ticks().saturating_sub(1) as f64 / c.rk4.control_rate_hz;
        for (i, f) in c.faults.iter().enumerate() {
            if f.start_s > last_tick_s {
                let case = if name.is_empty() {
                    String::new()
                } else {
                    format!("cases.{name}.")
                };
                eprintln!(
                    "pneu-sim: note: {case}faults[{i}] starts at {} s, after the last tick of the run ({last_tick_s} s): it never acts",
                    f.start_s
                );
            }
        }
    }
    std::fs::File::create(&summary_path).map_err(|e| {
        failed(format!(
            "cannot create the summary {}: {e}",
            summary_path.display()
        ))
    })?;

    let stop = install_interrupt_handler().unwrap_or_else(|e| {
        eprintln!("pneu-sim: {e}; Ctrl-C will not finish the log");
        StopFlag::new()
    });
    let mut logs = Vec::new();
    let result = run_cases(&config, |case, sim| {
        let ticks = sim.ticks();
        let bar = (std::io::stderr().is_terminal() && ticks >= PROGRESS_MIN_TICKS).then(|| {
            let bar = ProgressBar::new(ticks);
            if let Ok(style) = ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {msg} {wide_bar} {pos}/{len} ticks (eta {eta})",
            ) {
                bar.set_style(style);
            }
            bar.set_message(case.to_owned());
            bar
        });
        let mut on_progress = |done: u64, _total: u64| {
            if let Some(b) = &bar {
                b.set_position(done);
            }
        };
        let options = RunOptions {
            stop: Some(stop.clone()),
            progress: Some(&mut on_progress),
            progress_every: 1000,
        };
        let result = if args.no_log {
            sim.run_unlogged(options)
        } else {
            let path = case_log_path(&out, case);
            let log_options = LogOptions {
                compression: args.log_compression,
                ..LogOptions::default()
            };
            let mut log = McapLogger::create_with(&path, log_options)?;
            logs.push(path);
            sim.run(Some(&mut log), options)
        };
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        result
    })
    .map_err(|e| {
        remove_incomplete(&summary_path);
        bad_input(format!("{}: {e}", config.name))
    })?;
    let ticks: u64 = cases.iter().map(|c| c.1.ticks()).sum();
    if result.is_err() {
        // A failed run writes no summary: remove the file created above.
        remove_incomplete(&summary_path);
    }
    let summary = match result {
        Ok(s) => s,
        Err(e @ RunError::Log(LogError::Create { .. })) => return Err(failed(e.to_string())),
        Err(e @ RunError::Log(_)) => {
            // The log being written (the last one created) is incomplete:
            // remove it.
            let mut message = e.to_string();
            if let Some(path) = logs.last() {
                if remove_incomplete(path) {
                    message.push_str(&format!(
                        "; the incomplete log {} was removed",
                        path.display()
                    ));
                }
            }
            return Err(failed(message));
        }
        Err(e) => return Err(failed(e.to_string())),
    };
    if multi {
        print_table(&summary, None);
        for l in &logs {
            out!("log: {}", l.display());
        }
    } else {
        print_table(&summary, (!args.no_log).then_some(out.as_path()));
    }
    let json = serde_json::to_string_pretty(&summary).map_err(|e| failed(e.to_string()))?;
    std::fs::write(&summary_path, json + "\n").map_err(|e| {
        remove_incomplete(&summary_path);
        failed(format!(
            "cannot write the summary {}: {e}",
            summary_path.display()
        ))
    })?;
    out!("summary: {}", summary_path.display());
    if summary.interrupted {
        eprintln!(
            "pneu-sim: interrupted after {} of {ticks} ticks; the log and the summary cover them",
            summary.ticks
        );
        return Ok(130);
    }
    Ok(0)
}

fn number(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{v:.6}")
    } else {
        format!("{v:.6e}")
    }
}

fn print_table(s: &RunSummary, log: Option<&Path>) {
    let speed = if s.wall_time_s > 0.0 {
        format!(", {:.0}x real time", s.duration_s / s.wall_time_s)
    } else {
        String::new()
    };
    out!(
        "{}: {} ticks, {} s simulated in {:.4} s{speed}",
        s.scenario,
        s.ticks,
        s.duration_s,
        s.wall_time_s
    );
    let width = s
        .metrics
        .keys()
        .chain(s.final_state.keys())
        .map(|k| k.len())
        .max()
        .unwrap_or(0)
        .max(16);
    out!("{:<width$}  value", "metric");
    for (k, v) in &s.metrics {
        out!("{k:<width$}  {}", number(*v));
    }
    out!("{:<width$}  value", "final state (SI)");
    for (k, v) in &s.final_state {
        out!("{k:<width$}  {}", number(*v));
    }
    for f in &s.faults {
        out!(
            "fault {} {:?} at {} s: {} on {} ({})",
            f.event,
            f.edge,
            f.t_s,
            f.kind,
            f.target,
            f.cause
        );
    }
    if let Some(p) = log {
        out!("log: {}", p.display());
    }
}

#[cfg(test)]
mod tests {
    use super::remove_incomplete;

    #[test]
    fn remove_incomplete_removes_regular_files_only() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("partial.mcap");
        std::fs::write(&file, b"\x89MCAP0\r\n").unwrap();
        assert!(remove_incomplete(&file));
        assert!(!file.exists());
        assert!(!remove_incomplete(&file), "already gone");
        assert!(!remove_incomplete(dir.path()), "a folder");
        assert!(dir.path().exists());
        #[cfg(unix)]
        {
            let target = dir.path().join("target.mcap");
            std::fs::write(&target, b"x").unwrap();
            let link = dir.path().join("link.mcap");
            std::os::unix::fs::symlink(&target, &link).unwrap();
            assert!(!remove_incomplete(&link), "a symbolic link");
            assert!(link.exists() && target.exists());
            assert!(!remove_incomplete(std::path::Path::new("/dev/null")));
            assert!(std::path::Path::new("/dev/null").exists());
        }
    }
}
