//! How well could the robot follow if its ranges were better? Runs a following world with the
//! driving estimator replaced by the EKF fed *ideal* ranges: each exchange's true anchor–tag
//! distance plus Gaussian scatter of a chosen SD and no NLOS excess, the exchange times and the
//! robot's odometry as in the world. The figures bound what any estimator can reach on this array
//! and walk with ranges of that quality; beside them the same seeds driven by the truth and by the
//! world's own estimator on the simulated ranges.
//!
//! `cargo run --release --example following_floor -- [WORLD] [SEEDS] [SD_M,...]`
//! (defaults: `worlds/follow_hall.toml`, 20 seeds, SDs 0, 0.03 and 0.1 m).

use std::cell::RefCell;
use std::error::Error;
use std::rc::Rc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use uwb_localize::tracking::{EkfParams, RangeEkf};
use uwb_localize::{Estimate, Estimator, LocalizeError, Odometry, RangeFrame};
use uwb_sim::channel::{LinkOutcome, LinkPoses};
use uwb_sim::run::{NamedEstimator, Observer, RunReport, Simulation, UpdateResult};
use uwb_sim::scenario::Scenario;
use uwb_sim::scenario::follow::TRUTH;
use uwb_sim::world::World;

/// The last true range of each anchor, written as the exchanges happen and read by the estimator
/// of the same update (the simulation calls every exchange's observer before the estimators run).
type TrueRanges = Rc<RefCell<Vec<f64>>>;

/// The EKF on ideal ranges: each present range replaced by the truth plus N(0, sd²).
struct IdealRanges {
    ekf: RangeEkf,
    truth: TrueRanges,
    sd_m: f64,
    rng: ChaCha8Rng,
}

impl Estimator for IdealRanges {
    fn estimate(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
        let mut ideal = frame.clone();
        let truth = self.truth.borrow();
        for (i, r) in ideal.ranges.iter_mut().enumerate() {
            if r.is_some() {
                let n: f64 = self.rng.sample(StandardNormal);
                *r = Some(truth[i] + self.sd_m * n);
                // No levels: an ideal range carries no NLOS evidence to weigh.
                ideal.levels[i] = None;
            }
        }
        self.ekf.estimate(&ideal)
    }

    fn odometry(&mut self, odometry: &Odometry) -> Result<(), LocalizeError> {
        self.ekf.odometry(odometry)
    }
}

/// Records the true ranges for [`IdealRanges`] and the run's figures.
struct Recorder {
    truth: TrueRanges,
    report: RunReport,
}

impl Observer for Recorder {
    fn link(&mut self, link: &LinkOutcome, poses: &LinkPoses) {
        self.truth.borrow_mut()[link.anchor] = link.true_range_m;
        self.report.link(link, poses);
    }
    fn update(&mut self, update: &UpdateResult, world: &World) {
        self.report.update(update, world);
    }
}

/// What drives the robot in one arm of the comparison.
#[derive(Clone, Copy)]
enum Arm {
    Truth,
    World,
    Ideal(f64),
}

/// (distance error p95 m, bearing error p95 °, lost fraction) of one run.
fn run(scenario: &Scenario, seed: u64, arm: Arm) -> Result<(f64, f64, f64), Box<dyn Error>> {
    let mut scenario = scenario.clone();
    let follow = scenario
        .config
        .robot
        .follow
        .as_mut()
        .ok_or("the world has no [robot.follow] section")?;
    if matches!(arm, Arm::Truth) {
        follow.estimator = TRUTH.to_string();
    }
    let driver = follow.estimator.clone();
    let mut sim = Simulation::new(&scenario, seed)?;
    let truth: TrueRanges = Rc::new(RefCell::new(vec![0.0; sim.layout().len()]));
    if let Arm::Ideal(sd_m) = arm {
        let params = EkfParams {
            // The filter is told the scatter it gets (floored: a zero SD would make it rigid).
            range_sd_m: sd_m.max(0.005),
            ..EkfParams::default()
        };
        let ekf = RangeEkf::new(sim.layout().clone(), sim.assumed_tag_height(), params)?;
        let ideal = IdealRanges {
            ekf,
            truth: truth.clone(),
            sd_m,
            rng: ChaCha8Rng::seed_from_u64(seed),
        };
        sim.set_estimators(vec![NamedEstimator::new(&driver, Box::new(ideal))])?;
    }
    let mut recorder = Recorder {
        truth,
        report: RunReport::for_simulation(&sim),
    };
    sim.run(scenario.config.duration_s, &mut recorder);
    let (_, f) = recorder
        .report
        .following()
        .ok_or("the run reported no following")?;
    Ok((
        f.distance_error_p95_m,
        f.bearing_error_p95_deg,
        f.lost_fraction,
    ))
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let world = args.next().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/follow_hall.toml").into()
    });
    let seeds: u64 = match args.next() {
        Some(s) => s
            .parse()
            .map_err(|e| format!("SEEDS {s:?}: {e} (a count, e.g. 20)"))?,
        None => 20,
    };
    let sds: Vec<f64> = match args.next() {
        Some(list) => list
            .split(',')
            .map(|sd| match sd.trim().parse::<f64>() {
                Ok(v) if v >= 0.0 && v.is_finite() => Ok(v),
                _ => Err(format!("SD_M {sd:?}: not a finite SD ≥ 0 in metres")),
            })
            .collect::<Result<_, _>>()?,
        None => vec![0.0, 0.03, 0.10],
    };
    let scenario = Scenario::load(world.as_ref())?;
    let driver = scenario
        .config
        .robot
        .follow
        .as_ref()
        .map(|f| f.estimator.clone())
        .ok_or_else(|| format!("{world}: no [robot.follow] section"))?;
    let mut arms = vec![("truth".to_string(), Arm::Truth)];
    arms.push((format!("{driver}, simulated ranges"), Arm::World));
    for &sd in &sds {
        arms.push((format!("ekf, ideal ranges ± {sd} m"), Arm::Ideal(sd)));
    }
    println!("{world}, {seeds} seeds (mean of the runs' figures)\n");
    println!("| driven by | distance error p95 m | bearing error p95 ° | lost % |");
    println!("|---|---|---|---|");
    for (label, arm) in arms {
        let (mut d, mut b, mut l) = (0.0, 0.0, 0.0);
        for seed in 1..=seeds {
            let (dp, bp, lf) = run(&scenario, seed, arm)?;
            d += dp;
            b += bp;
            l += lf;
        }
        let n = seeds as f64;
        println!(
            "| {label} | {:.3} | {:.1} | {:.2} |",
            d / n,
            b / n,
            100.0 * l / n
        );
    }
    Ok(())
}
