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
//! Exit status: 0 done; 1 the run failed (the plant diverged or left its
//! physical domain, a file could not be created or written: a missing
//! permission, a read-only or full disk); 2 bad input (unknown scenario,
//! unknown key, wrong type, out-of-range or non-finite value, two output
//! paths naming the same file, bad option), in which case no file is
//! created; 130 interrupted (SIGINT, SIGTERM or SIGHUP), with the log
//! finished and the summary written. Further signals while the log and the
//! summary are being finished are taken as the same request: they never cut
//! the finishing short. A closed or full stdout or stderr never changes the
//! status: the summary is written before the table is printed.
//!
//! Files: the summary and every log are written under a temporary name in
//! their folder and renamed into place when complete (`pneu_sim::output`),
//! so a path holds either a complete file or what it held before the run. A
//! diverged run keeps its log (up to the failing tick) and writes no
//! summary. The output paths (`--out`, each case's log, `--summary`), the
//! scenario file and a replayed recording (`controller.file`) are compared
//! after resolving links, `.` and `..`; an output that names the same file
//! as another output or an input is bad input. Devices (`/dev/null`, `/dev/full`) and
//! named pipes are written in place.
//!
//! Messages quote user text (names, lines of a scenario file) bounded and
//! with control characters escaped (`pneu_sim::text`).

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use pneu_sim::config::Override;
use pneu_sim::log::{
    install_interrupt_handler, LogCompression, LogError, LogOptions, McapLogger, StopFlag,
};
use pneu_sim::output::{is_special, OutputFile};
use pneu_sim::scenario::builtin::{builtin, load_builtin, BUILTIN, DEFAULT_SCENARIO};
use pneu_sim::scenario::{
    case_log_path, run_cases, ControllerConfig, RunError, RunOptions, RunSummary, ScenarioConfig,
    Simulation,
};
use pneu_sim::text::{bounded_message, excerpt};
use std::ffi::{OsStr, OsString};
use std::io::{IsTerminal, Write as _};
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
        name: OsString,
    },
    /// Run a scenario and print its metrics.
    Run(RunArgs),
}

#[derive(Args, Debug)]
struct RunArgs {
    /// A built-in scenario's name or a scenario file ending in .toml
    /// [default: the built-in default scenario].
    scenario: Option<OsString>,
    /// The MCAP log to write [default: <scenario name>.mcap].
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// The summary to write [default: <scenario name>.summary.json].
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
    /// Override a scenario key before validation; the value is TOML
    /// (`--set plant.mass=1.5`, `--set 'faults[0].end_s=2.0'`). An inline
    /// table merges key by key (`--set 'plant.valve={tau=0.01}'`); one with
    /// `kind` replaces the table whole. Repeatable.
    #[arg(
        long = "set",
        value_name = "KEY.PATH=VALUE",
        allow_hyphen_values = true
    )]
    set: Vec<OsString>,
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

/// Standard output: a write error (a closed pipe, a full disk) never
/// panics and never changes the exit status of a run; after one, nothing
/// more is written.
#[derive(Default)]
struct Stdout {
    error: Option<std::io::Error>,
}

impl Stdout {
    fn line(&mut self, args: std::fmt::Arguments<'_>) {
        if self.error.is_none() {
            if let Err(e) = writeln!(std::io::stdout().lock(), "{args}") {
                self.error = Some(e);
            }
        }
    }

    /// The exit status of `list` and `show`, whose output is their product:
    /// 0 when stdout was closed by its reader (`pneu-sim list | head`), 1
    /// for any other write error.
    fn status(&self) -> u8 {
        match &self.error {
            None => 0,
            Some(e) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
            Some(e) => {
                note(&format!("cannot write to stdout: {e}"));
                1
            }
        }
    }

    /// After a run, whose output is its files: says on stderr that the
    /// table could not be printed (unless its reader closed stdout); the
    /// exit status stays the run's.
    fn report(&self) {
        if let Some(e) = &self.error {
            if e.kind() != std::io::ErrorKind::BrokenPipe {
                note(&format!(
                    "cannot write to stdout: {e}; the files are complete"
                ));
            }
        }
    }
}

macro_rules! out {
    ($o:expr, $($arg:tt)*) => { $o.line(format_args!($($arg)*)) };
}

/// Writes `pneu-sim: MESSAGE` to stderr, bounded ([`bounded_message`]); a
/// write error is ignored (a closed or full stderr must not change the
/// exit status).
fn note(message: &str) {
    let _ = writeln!(
        std::io::stderr().lock(),
        "pneu-sim: {}",
        bounded_message(message)
    );
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut o = Stdout::default();
    let result = match cli.command {
        Command::List => {
            for b in BUILTIN {
                let description = ScenarioConfig::from_toml(b.toml, &[])
                    .map(|c| c.description)
                    .unwrap_or_default();
                out!(o, "{:<24} {description}", b.name);
            }
            Ok(o.status())
        }
        Command::Show { name } => match name.to_str().and_then(builtin) {
            Some(b) => {
                out!(o, "{}", b.toml.trim_end());
                Ok(o.status())
            }
            None => Err(bad_input(
                pneu_sim::scenario::ScenarioError::Unknown {
                    name: name.to_string_lossy().into_owned(),
                }
                .to_string(),
            )),
        },
        Command::Run(args) => run(args, &mut o),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            note(&f.message);
            ExitCode::from(f.status)
        }
    }
}

/// Reads the scenario (built-in or file) with the overrides applied; also
/// returns the scenario file's path, if it is one.
fn load(args: &RunArgs) -> Result<(ScenarioConfig, Option<PathBuf>), Fail> {
    let mut overrides = Vec::with_capacity(args.set.len() + 1);
    for text in &args.set {
        let shown = excerpt(&text.to_string_lossy());
        let text = text
            .to_str()
            .ok_or_else(|| bad_input(format!("--set {shown}: is not UTF-8 text")))?;
        overrides
            .push(Override::parse(text).map_err(|e| bad_input(format!("--set {shown}: {e}")))?);
    }
    if let Some(d) = args.duration {
        overrides.push(Override {
            key: "duration_s".into(),
            value: toml::Value::Float(d),
        });
    }
    let name = args
        .scenario
        .as_deref()
        .unwrap_or(OsStr::new(DEFAULT_SCENARIO));
    let shown = excerpt(&name.to_string_lossy());
    // A name that is not UTF-8 can only be a file.
    let builtin_name = name.to_str().filter(|n| builtin(n).is_some());
    let is_file = name.as_encoded_bytes().ends_with(b".toml")
        || (builtin_name.is_none() && Path::new(name).is_file());
    if is_file {
        let text = std::fs::read_to_string(name)
            .map_err(|e| bad_input(format!("cannot read the scenario file {shown}: {e}")))?;
        ScenarioConfig::from_toml(&text, &overrides)
            .map(|c| (c, Some(PathBuf::from(name))))
            .map_err(|e| bad_input(format!("{shown}: {e}")))
    } else {
        load_builtin(&name.to_string_lossy(), &overrides)
            .map(|c| (c, None))
            .map_err(|e| bad_input(format!("{shown}: {e}")))
    }
}

/// `path` as a message shows it ([`excerpt`]).
fn shown(path: &Path) -> String {
    excerpt(&path.to_string_lossy())
}

/// Checks that a file can be created at `path`: its folder exists and it is
/// not a folder itself.
fn check_output(option: &str, path: &Path) -> Result<(), Fail> {
    if path.is_dir() {
        return Err(bad_input(format!("{option} {}: is a folder", shown(path))));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent {
        if !dir.is_dir() {
            return Err(bad_input(format!(
                "{option} {}: the folder {} does not exist",
                shown(path),
                shown(dir)
            )));
        }
    }
    Ok(())
}

/// The run's files by role, for [`check_distinct`].
struct Named<'a> {
    role: String,
    path: &'a Path,
    /// Read, not written (the scenario file, a replayed recording): two
    /// inputs may be the same file.
    input: bool,
}

/// Fails (bad input) when two of `files`, not both inputs, are the same file: compared after
/// resolving the folder (symbolic links, `.`, `..`) and, for files that
/// exist, by device and inode (hard links). Devices such as `/dev/null` may
/// be named more than once.
fn check_distinct(files: &[Named<'_>]) -> Result<(), Fail> {
    let keys: Vec<Option<FileKey>> = files.iter().map(|f| FileKey::of(f.path)).collect();
    for i in 0..files.len() {
        for j in 0..i {
            if files[i].input && files[j].input {
                continue;
            }
            if let (Some(a), Some(b)) = (&keys[i], &keys[j]) {
                if a.same(b) {
                    return Err(bad_input(format!(
                        "{} {} and {} {} are the same file",
                        files[j].role,
                        shown(files[j].path),
                        files[i].role,
                        shown(files[i].path)
                    )));
                }
            }
        }
    }
    Ok(())
}

/// What identifies a file: its resolved path and, if it exists, its device
/// and inode.
struct FileKey {
    resolved: PathBuf,
    id: Option<(u64, u64)>,
}

impl FileKey {
    /// `None` for a special file (a device or a pipe, written in place).
    fn of(path: &Path) -> Option<Self> {
        if is_special(path) {
            return None;
        }
        let resolved = std::fs::canonicalize(path).unwrap_or_else(|_| {
            let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
            let dir = std::fs::canonicalize(dir.unwrap_or(Path::new(".")))
                .unwrap_or_else(|_| dir.unwrap_or(Path::new(".")).to_path_buf());
            dir.join(path.file_name().unwrap_or_default())
        });
        #[cfg(unix)]
        let id = {
            use std::os::unix::fs::MetadataExt as _;
            std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
        };
        #[cfg(not(unix))]
        let id = None;
        Some(Self { resolved, id })
    }

    fn same(&self, other: &Self) -> bool {
        self.resolved == other.resolved || (self.id.is_some() && self.id == other.id)
    }
}

fn run(args: RunArgs, o: &mut Stdout) -> Result<u8, Fail> {
    // Everything is validated before any file is created.
    let (config, input_file) = load(&args)?;
    let scenario = excerpt(&config.name);
    let cases = config
        .expand_cases()
        .map_err(|e| bad_input(format!("{scenario}: {e}")))?;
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
    }
    check_output("--summary", &summary_path)?;
    let log_paths: Vec<PathBuf> = if args.no_log {
        Vec::new()
    } else {
        cases.iter().map(|(c, _)| case_log_path(&out, c)).collect()
    };
    let mut files: Vec<Named<'_>> = log_paths
        .iter()
        .zip(&cases)
        .map(|(p, (c, _))| Named {
            role: if c.is_empty() {
                "--out".to_owned()
            } else {
                format!("the log of case {}", excerpt(c))
            },
            path: p,
            input: false,
        })
        .collect();
    files.push(Named {
        role: "--summary".into(),
        path: &summary_path,
        input: false,
    });
    if let Some(f) = &input_file {
        files.push(Named {
            role: "the scenario file".into(),
            path: f,
            input: true,
        });
    }
    // A replayed recording is an input too: a log path naming it would
    // overwrite the recording.
    let recordings: Vec<(String, PathBuf)> = cases
        .iter()
        .filter_map(|(c, cfg)| match &cfg.controller {
            ControllerConfig::Replay(r) => {
                let role = if c.is_empty() {
                    "the recording controller.file".to_owned()
                } else {
                    format!("the recording cases.{}.controller.file", excerpt(c))
                };
                Some((role, PathBuf::from(&r.file)))
            }
            _ => None,
        })
        .collect();
    files.extend(recordings.iter().map(|(role, path)| Named {
        role: role.clone(),
        path,
        input: true,
    }));
    check_distinct(&files)?;
    // Every case is built (and so validated) before any file is created, so
    // that the summary file can be reserved before the run: a path where it
    // cannot be written fails now, not after a long run.
    for (name, c) in &cases {
        Simulation::new(c).map_err(|e| {
            let e = if name.is_empty() {
                e
            } else {
                e.prefixed(&format!("cases.{}", excerpt(name)))
            };
            bad_input(format!("{scenario}: {e}"))
        })?;
    }
    // A fault that starts after the last tick never acts (valid, since
    // `--duration` may shorten a scenario, but worth saying): one note per
    // case, with the count.
    for (name, c) in &cases {
        let last_tick_s = c.ticks().saturating_sub(1) as f64 / c.rk4.control_rate_hz;
        let late: Vec<usize> = (0..c.faults.len())
            .filter(|&i| c.faults[i].start_s > last_tick_s)
            .collect();
        if let Some(&first) = late.first() {
            let case = if name.is_empty() {
                String::new()
            } else {
                format!("cases.{}.", excerpt(name))
            };
            let more = if late.len() > 1 {
                format!(" (and {} more faults)", late.len() - 1)
            } else {
                String::new()
            };
            note(&format!(
                "note: {case}faults[{first}]{more} starts at {} s, after the last tick of the run ({last_tick_s} s): it never acts",
                c.faults[first].start_s
            ));
        }
    }
    // The handler is installed before any file exists: from here on a
    // signal finishes the log and the summary.
    let stop = install_interrupt_handler().unwrap_or_else(|e| {
        note(&format!("{e}; Ctrl-C will not finish the log"));
        StopFlag::new()
    });
    let summary_file = OutputFile::reserve(&summary_path).map_err(|e| {
        failed(format!(
            "cannot create the summary {}: {e}",
            shown(&summary_path)
        ))
    })?;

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
    .map_err(|e| bad_input(format!("{scenario}: {e}")))?;
    let ticks: u64 = cases.iter().map(|c| c.1.ticks()).sum();
    // A failed run writes no summary: `summary_file` is dropped, which
    // removes its temporary file and leaves any previous summary alone.
    let summary = match result {
        Ok(s) => s,
        Err(e @ RunError::Log(LogError::Create { .. })) => return Err(failed(e.to_string())),
        Err(e @ RunError::Log(_)) => {
            // The log being written (the last one created) is incomplete:
            // its temporary file is gone, the path keeps what it held.
            let mut message = e.to_string();
            if let Some(path) = logs.last() {
                message.push_str(&format!("; the log {} was not written", shown(path)));
            }
            return Err(failed(message));
        }
        Err(e) => return Err(failed(e.to_string())),
    };
    // The summary is written before anything is printed: a closed stdout
    // cannot cost it.
    let json = serde_json::to_string_pretty(&summary).map_err(|e| failed(e.to_string()))?;
    summary_file.commit((json + "\n").as_bytes()).map_err(|e| {
        failed(format!(
            "cannot write the summary {}: {e}",
            shown(&summary_path)
        ))
    })?;
    if multi {
        print_table(o, &summary, None);
        for l in &logs {
            out!(o, "log: {}", l.display());
        }
    } else {
        print_table(o, &summary, (!args.no_log).then_some(out.as_path()));
    }
    out!(o, "summary: {}", summary_path.display());
    o.report();
    if summary.interrupted {
        note(&format!(
            "interrupted after {} of {ticks} ticks; the log and the summary cover them",
            summary.ticks
        ));
        return Ok(130);
    }
    if stop.is_stop_requested() {
        note("interrupted after the last tick; the log and the summary are complete");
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

fn print_table(o: &mut Stdout, s: &RunSummary, log: Option<&Path>) {
    let speed = if s.wall_time_s > 0.0 {
        format!(", {:.0}x real time", s.duration_s / s.wall_time_s)
    } else {
        String::new()
    };
    out!(
        o,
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
    out!(o, "{:<width$}  value", "metric");
    for (k, v) in &s.metrics {
        out!(o, "{k:<width$}  {}", number(*v));
    }
    out!(o, "{:<width$}  value", "final state (SI)");
    for (k, v) in &s.final_state {
        out!(o, "{k:<width$}  {}", number(*v));
    }
    for f in &s.faults {
        out!(
            o,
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
        out!(o, "log: {}", p.display());
    }
}
