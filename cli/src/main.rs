//! `etalon`: the command-line tool. Exit status 0 on success, 1 when a solve
//! did not converge (its report is still written, marked so), 2 for bad
//! usage or bad input.

/// `println!` that drops what a closed standard output (`etalon ... |
/// head`) cannot take, instead of panicking: the command goes on, writes
/// its files and exits with its own status.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!`, as [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

mod commands;
mod plot;
mod sites;
mod values;

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use etalon::Model;
use etalon::io::write_atomic;

use commands::{calibrate, compensate, demo, fk, identify, plan, simulate, urdf};

#[derive(Parser)]
#[command(name = "etalon", version, about = "Geometric calibration of serial robots", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Pose (and Jacobian) of the end effector for given readings.
    Fk(fk::FkArgs),
    /// Simulate a perturbed robot measured by an instrument; write data and truth.
    Simulate(simulate::SimulateArgs),
    /// Identifiability report: what a method can identify, from data or random poses.
    Identify(identify::IdentifyArgs),
    /// Plan which configurations to measure: greedy design for accuracy on new poses.
    Plan(plan::PlanArgs),
    /// Calibrate a robot from measurements; write the calibrated robot and a report.
    Calibrate(calibrate::CalibrateArgs),
    /// Simulate and calibrate bundled robots with every available method.
    Demo(demo::DemoArgs),
    /// Rewrite targets for a controller that knows only the nominal model.
    Compensate(compensate::CompensateArgs),
    /// Import a URDF chain as a robot file (an exact Khalil-Kleinfinger table).
    Import(urdf::ImportArgs),
    /// Write a calibrated robot back into the URDF it was imported from.
    Export(urdf::ExportArgs),
}

/// The robot every command names.
#[derive(Args)]
pub(crate) struct RobotArg {
    /// Robot file (YAML), a URDF (imported in memory: see --base, --tip), or
    /// the name of a bundled robot (puma560, panda, ...).
    #[arg(long, value_name = "R.yaml")]
    pub(crate) robot: String,
    #[command(flatten)]
    pub(crate) chain: urdf::ChainArgs,
}

/// A failure with its exit status.
pub(crate) enum Failure {
    /// Bad usage or input: exit 2.
    Input(String),
    /// The solve did not converge: exit 1 (outputs written).
    NotConverged,
}

impl<E: std::fmt::Display> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Input(e.to_string())
    }
}

pub(crate) type Result<T> = std::result::Result<T, Failure>;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Fk(a) => fk::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Identify(a) => identify::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Compensate(a) => compensate::run(a),
        Command::Import(a) => urdf::run_import(a),
        Command::Export(a) => urdf::run_export(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::NotConverged) => ExitCode::from(1),
        Err(Failure::Input(m)) => {
            eprintln!("etalon: error: {m}");
            ExitCode::from(2)
        }
    }
}

/// A progress line, on a terminal only.
pub(crate) fn progress(msg: &str) {
    if std::io::stderr().is_terminal() {
        eprintln!("etalon: {msg}");
    }
}

/// Every mistake of a robot file, each on an `etalon: error:` line.
pub(crate) fn every_mistake(e: etalon::model::ModelError) -> Failure {
    Failure::Input(e.to_string().replace('\n', "\netalon: error: "))
}

/// The robot file, a URDF's chain, or a shipped robot by name.
pub(crate) fn load_robot(arg: &RobotArg) -> Result<Model> {
    let path = Path::new(&arg.robot);
    let (base, tip) = (arg.chain.base.as_deref(), arg.chain.tip.as_deref());
    if arg.robot.ends_with(".urdf") {
        let urdf = etalon::urdf::Urdf::from_file(path)?;
        return Ok(etalon::urdf::import(&urdf, base, tip)?.model);
    }
    if base.is_some() || tip.is_some() {
        return Err(Failure::Input(format!(
            "--base and --tip choose the chain of a URDF; `{}` is not a .urdf file",
            arg.robot
        )));
    }
    if etalon_robots::names_a_file(&arg.robot) {
        Model::from_file(path).map_err(every_mistake)
    } else if let Some(model) = etalon_robots::shipped_model(&arg.robot) {
        Ok(model.clone())
    } else {
        let names: Vec<&str> = etalon_robots::ROBOTS.iter().map(|(n, _)| *n).collect();
        Err(Failure::Input(format!(
            "no robot file `{}` and no bundled robot of that name (bundled: {})",
            arg.robot,
            names.join(", ")
        )))
    }
}

/// Writes an output file whole or not at all.
pub(crate) fn write(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, text.as_bytes()).map_err(|e| Failure::Input(format!("cannot write `{}`: {e}", path.display())))
}
