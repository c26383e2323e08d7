//! `bilated sim`: one 7 s lock-step trial of the simulated world, as fast as the machine
//! goes; optionally recorded to MCAP and summarised as one JSON line.

use std::{path::PathBuf, process::ExitCode};

use bilateral::{ControllerConfig, Method, Mode};
use clap::{
    Args as ClapArgs, ValueEnum,
    builder::{PossibleValue, PossibleValuesParser, TypedValueParser},
};
use serde_json::json;
use sim_touch::{
    Drive, PolicyTiming, ReplayPolicy, Scenario, TrialSummary,
    recording::{TrialRecording, trial_metadata},
    run_trial,
};

use crate::{EXIT_BAD_INPUT, fail};

/// Who drives the slave in the trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimMethod {
    /// The simulated operator under 4ch bilateral control.
    #[value(name = "teleop-4ch")]
    Teleop4ch,
    /// The simulated operator under position-symmetric control.
    #[value(name = "teleop-possym")]
    TeleopPossym,
    /// Nobody: both devices hold their start pose.
    Hold,
    /// A policy commands the slave (with the paper's 20 ms hold and latency).
    Autonomous,
}

/// `--law`: the method names of `bilateral::Method`'s table, each with what its command does
/// to the slave law (clap lists and checks them as it would a `ValueEnum`'s).
fn law_parser() -> impl clap::builder::TypedValueParser<Value = Method> {
    let values = Method::ALL.map(|m| {
        PossibleValue::new(m.name()).help(match m {
            Method::Sm4ch => "Slave→master command (θ, θ̇, τ)",
            Method::Ss4ch => "Slave→slave command; τcmd = −τ̂s",
            Method::SmWoForce => "Position-only command",
        })
    });
    PossibleValuesParser::new(values).map(|name| name.parse::<Method>().expect("a listed name"))
}

/// Arguments of `bilated sim`.
#[derive(Debug, ClapArgs)]
pub struct Args {
    /// Scenario file (TOML, see scenarios/).
    #[arg(long)]
    scenario: PathBuf,
    /// Who drives the slave.
    #[arg(long, value_enum)]
    method: SimMethod,
    /// Trial seed (human variation, food placement).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Record the trial to this MCAP file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print a one-line JSON summary on stdout.
    #[arg(long)]
    json: bool,
    /// Autonomous: replay the master recorded in this demonstration MCAP as the command.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Autonomous: how the command maps onto the slave law.
    #[arg(long, value_parser = law_parser(), default_value_t = Method::Sm4ch)]
    law: Method,
}

/// The master's (θ, θ̇, τres) every 20 ms of a recorded demonstration.
fn replay_frames(path: &PathBuf) -> Result<Vec<[f64; 9]>, String> {
    let rec = recorder::read_file(path).map_err(|e| e.to_string())?;
    if rec.master.is_empty() {
        return Err(format!("{}: no /master/joints samples to replay", path.display()));
    }
    Ok(rec
        .master
        .iter()
        .step_by(20)
        .map(|s| bilateral::nine(s.theta, s.dtheta, s.tau_res))
        .collect())
}

fn summary_json(args: &Args, s: &TrialSummary, scenario: &Scenario) -> serde_json::Value {
    json!({
        "scenario": scenario.name,
        "method": args.method.to_possible_value().map(|v| v.get_name().to_owned()),
        "seed": args.seed,
        "success": s.verdict.success,
        "reason": s.verdict.reason.map(|r| r.name()),
        "time_s": s.verdict.time_s,
        "peak_food_force_n": s.peak_food_force_n,
        "peak_spoon_plate_n": s.peak_spoon_plate_n,
        "hash": format!("{:016x}", s.hash),
        "samples": s.samples,
        "rejected_commands": s.rejected_commands,
        "out": args.out.as_ref().map(|p| p.display().to_string()),
    })
}

/// Runs `bilated sim`.
pub fn main(args: Args) -> ExitCode {
    let scenario = match Scenario::load(&args.scenario) {
        Ok(s) => s,
        Err(e) => return fail(EXIT_BAD_INPUT, e),
    };
    let controller = ControllerConfig::default();
    let mut replay: Option<ReplayPolicy> = None;
    let drive = match args.method {
        SimMethod::Teleop4ch => Drive::Teleop(Mode::Teleop4ch),
        SimMethod::TeleopPossym => Drive::Teleop(Mode::TeleopPossym),
        SimMethod::Hold => Drive::Hold,
        SimMethod::Autonomous => {
            let Some(path) = &args.replay else {
                return fail(
                    EXIT_BAD_INPUT,
                    "--method autonomous needs a policy: --replay DEMO.mcap",
                );
            };
            let frames = match replay_frames(path) {
                Ok(f) => f,
                Err(e) => return fail(EXIT_BAD_INPUT, e),
            };
            let method = args.law;
            let policy = replay.insert(ReplayPolicy::new(frames, 1.0, method.dims()));
            Drive::Autonomous { method, policy, timing: PolicyTiming::default() }
        }
    };
    let mode_name =
        args.method.to_possible_value().map(|v| v.get_name().to_owned()).unwrap_or_default();
    let mut recording = match &args.out {
        None => None,
        Some(out) => {
            let config_toml = format!(
                "# bilated sim\nmethod = \"{mode_name}\"\nseed = {}\nlaw = \"{}\"\n\n[controller]\n{}",
                args.seed,
                args.law.name(),
                toml::to_string(&controller).unwrap_or_default()
            );
            let meta = trial_metadata(&scenario, args.seed, &mode_name, config_toml);
            match TrialRecording::create(out, meta) {
                Ok(r) => Some(r),
                Err(e) => return fail(EXIT_BAD_INPUT, e),
            }
        }
    };
    let result = run_trial(
        &scenario,
        drive,
        args.seed,
        &controller,
        recording.as_mut().map(|r| r.sink() as &mut dyn sim_touch::TrialSink),
    );
    let summary = match result {
        Ok(s) => s,
        Err(e) => return fail(EXIT_BAD_INPUT, e),
    };
    if let Some(Err(e)) = recording.map(TrialRecording::finish) {
        return fail(1, e);
    }
    if args.json {
        println!("{}", summary_json(&args, &summary, &scenario));
    } else {
        let v = &summary.verdict;
        println!(
            "{}: {} ({:.3} s), hash {:016x}",
            scenario.name,
            v.reason.map_or("success", |r| r.name()),
            v.time_s,
            summary.hash
        );
    }
    ExitCode::SUCCESS
}
