//! Where a moving thing is at a given time: static poses, waypoint paths, the paper's square and
//! circle (Sec. 3.1.1), and paths replayed from a recorded trajectory.
//!
//! Waypoint paths (and the square) turn as bodies do, at a bounded yaw rate ω: each corner is cut by
//! a circular arc of radius R = v/ω tangent to both legs, walked at the path's speed (a person walking
//! at 1 m/s turns with a radius of about 0.6 m at 90°/s). Where the arc would need more than half of
//! either leg (a sharp turn, a short leg), the walker instead stops at the waypoint and turns on the
//! spot at ω, as people and differential-drive robots do; either way the yaw rate never exceeds ω.

use super::recorded_path::RecordedPath;
use super::waypoint_path::Polyline;
use crate::scenario::{MAX_DURATION_S, MAX_EXTENT_M};
use nalgebra::{Point2, Vector2};
use serde::Deserialize;

/// A path in the floor plane, as written in a scenario file (`kind = "..."`). Positions in metres in
/// the world frame, speeds in m/s, headings in degrees counter-clockwise from +x.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathConfig {
    /// Standing still at `position`, facing `heading_deg` (default 0).
    Static {
        /// Position, metres.
        position: [f64; 2],
        /// Facing, degrees (default 0).
        #[serde(default)]
        heading_deg: f64,
    },
    /// Walking through `points` in order at `speed_mps`; facing follows the walking direction. Without
    /// `looped` the walker stops at the last point, still facing the last leg's direction.
    Waypoints {
        /// At least two points, metres.
        points: Vec<[f64; 2]>,
        /// Walking speed, m/s (> 0).
        speed_mps: f64,
        /// Return to the first point and repeat (default false).
        #[serde(default)]
        looped: bool,
        /// Time the walk starts, seconds (default 0): before it the walker stands at the first point.
        #[serde(default)]
        start_s: f64,
        /// Fastest turn at a waypoint, degrees per second (default 90).
        #[serde(default = "default_yaw_rate")]
        max_yaw_rate_deg_s: f64,
        /// Seconds to stand at each point before walking on, in the order of `points` (default
        /// none; missing entries are 0). A walker that stops turns on the spot there.
        #[serde(default)]
        dwell_s: Vec<f64>,
        /// How fast the walker speeds up from rest and slows down to rest, m/s² (default: at once).
        /// People start and stop walking at about 1 m/s² (a step or two to reach their pace).
        #[serde(default)]
        accel_mps2: Option<f64>,
    },
    /// The paper's square (Fig. 7a): side `side_m`, centred on `center` (default origin), starting at
    /// the middle of the +x side and walking counter-clockwise, looping.
    Square {
        /// Centre, metres (default [0, 0]).
        #[serde(default)]
        center: [f64; 2],
        /// Side length, metres (> 0).
        side_m: f64,
        /// Speed, m/s (> 0).
        speed_mps: f64,
        /// Fastest turn at a corner, degrees per second (default 90).
        #[serde(default = "default_yaw_rate")]
        max_yaw_rate_deg_s: f64,
    },
    /// The paper's circle (Fig. 7b): radius `radius_m` around `center`, starting at +x,
    /// counter-clockwise, looping.
    Circle {
        /// Centre, metres (default [0, 0]).
        #[serde(default)]
        center: [f64; 2],
        /// Radius, metres (> 0).
        radius_m: f64,
        /// Speed, m/s (> 0).
        speed_mps: f64,
    },
    /// Replayed from a trajectory file (CSV: time, x, y and optionally heading; see
    /// [`super::recorded_path`]), relative to the scenario file; simulated time 0 is its first sample.
    Recorded {
        /// The file.
        file: String,
    },
}

/// Default [`PathConfig::Waypoints::max_yaw_rate_deg_s`]: 90°/s, a brisk walker's or a person-following
/// robot's turn.
pub const DEFAULT_MAX_YAW_RATE_DEG_S: f64 = 90.0;

fn default_yaw_rate() -> f64 {
    DEFAULT_MAX_YAW_RATE_DEG_S
}

/// Why a path was refused; the caller adds the file and field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// A number is not finite.
    #[error("{0} must be finite")]
    NotFinite(&'static str),
    /// A length or speed is not positive.
    #[error("{0} must be > 0")]
    NotPositive(&'static str),
    /// Too few waypoints, or consecutive duplicates only.
    #[error("a waypoint path needs at least two distinct points")]
    TooFewPoints,
    /// A number beyond its physical bound.
    #[error("{0} must be at most {1} in magnitude")]
    TooLarge(&'static str, f64),
    /// A duration is negative.
    #[error("{0} must be ≥ 0")]
    Negative(&'static str),
    /// More dwell times than points.
    #[error("dwell_s has more entries than points")]
    TooManyDwells,
    /// A recorded path's file is unreadable or malformed (the message names file and line).
    #[error("{0}")]
    Recorded(String),
}

/// Fastest path accepted, m/s: faster than any robot or person uwbsim simulates follows.
pub const MAX_SPEED_MPS: f64 = 50.0;
/// Fastest turn accepted, °/s.
pub const MAX_YAW_RATE_DEG_S: f64 = 3600.0;

/// A compiled path: position and heading as functions of time.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    kind: Kind,
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Static {
        position: Point2<f64>,
        heading: f64,
    },
    Polyline(Polyline),
    Circle {
        center: Point2<f64>,
        radius: f64,
        speed: f64,
    },
    Recorded(std::sync::Arc<RecordedPath>),
}

/// A pose in the floor plane: position (metres) and heading (radians, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPose {
    /// Position, metres.
    pub position: Point2<f64>,
    /// Heading, radians.
    pub heading: f64,
}

fn finite(v: f64, name: &'static str) -> Result<f64, PathError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(PathError::NotFinite(name))
    }
}

fn positive(v: f64, name: &'static str) -> Result<f64, PathError> {
    if finite(v, name)? > 0.0 {
        Ok(v)
    } else {
        Err(PathError::NotPositive(name))
    }
}

fn at_most(v: f64, bound: f64, name: &'static str) -> Result<f64, PathError> {
    if finite(v, name)?.abs() <= bound {
        Ok(v)
    } else {
        Err(PathError::TooLarge(name, bound))
    }
}

fn length(v: f64, name: &'static str) -> Result<f64, PathError> {
    at_most(positive(v, name)?, MAX_EXTENT_M, name)
}

fn speed(v: f64) -> Result<f64, PathError> {
    at_most(positive(v, "speed_mps")?, MAX_SPEED_MPS, "speed_mps")
}

fn yaw_rate(v: f64) -> Result<f64, PathError> {
    Ok(at_most(
        positive(v, "max_yaw_rate_deg_s")?,
        MAX_YAW_RATE_DEG_S,
        "max_yaw_rate_deg_s",
    )?
    .to_radians())
}

fn point(p: [f64; 2], name: &'static str) -> Result<Point2<f64>, PathError> {
    Ok(Point2::new(
        at_most(p[0], MAX_EXTENT_M, name)?,
        at_most(p[1], MAX_EXTENT_M, name)?,
    ))
}

impl Trajectory {
    /// Compiles a path, checking its numbers; a recorded path's file is relative to the working
    /// directory.
    pub fn new(config: &PathConfig) -> Result<Self, PathError> {
        Self::in_directory(config, std::path::Path::new("."))
    }

    /// Compiles a path whose files are relative to `directory` (the scenario file's).
    pub fn in_directory(
        config: &PathConfig,
        directory: &std::path::Path,
    ) -> Result<Self, PathError> {
        let kind = match config {
            PathConfig::Static {
                position,
                heading_deg,
            } => Kind::Static {
                position: point(*position, "position")?,
                heading: finite(*heading_deg, "heading_deg")?.to_radians(),
            },
            PathConfig::Waypoints {
                points,
                speed_mps,
                looped,
                start_s,
                max_yaw_rate_deg_s,
                dwell_s,
                accel_mps2,
            } => {
                let accel = match accel_mps2 {
                    Some(a) => Some(at_most(positive(*a, "accel_mps2")?, 100.0, "accel_mps2")?),
                    None => None,
                };
                if dwell_s.len() > points.len() {
                    return Err(PathError::TooManyDwells);
                }
                let mut pts: Vec<Point2<f64>> = Vec::with_capacity(points.len() + 1);
                let mut dwell: Vec<f64> = Vec::with_capacity(points.len() + 1);
                for (k, p) in points.iter().enumerate() {
                    let p = point(*p, "points")?;
                    let d = dwell_s.get(k).copied().unwrap_or(0.0);
                    if !(at_most(d, MAX_DURATION_S, "dwell_s")? >= 0.0) {
                        return Err(PathError::Negative("dwell_s"));
                    }
                    // Consecutive duplicates would make a zero-length leg with no heading; a
                    // duplicate's dwell is its point's.
                    match (pts.last(), dwell.last_mut()) {
                        (Some(q), Some(last)) if (p - q).norm() <= 1e-9 => *last += d,
                        _ => {
                            pts.push(p);
                            dwell.push(d);
                        }
                    }
                }
                if pts.len() < 2 {
                    return Err(PathError::TooFewPoints);
                }
                if *looped && (pts[0] - pts[pts.len() - 1]).norm() > 1e-9 {
                    pts.push(pts[0]);
                }
                Kind::Polyline(Polyline::new(
                    pts,
                    &dwell,
                    speed(*speed_mps)?,
                    accel,
                    yaw_rate(*max_yaw_rate_deg_s)?,
                    *looped,
                    at_most(*start_s, MAX_DURATION_S, "start_s")?,
                ))
            }
            PathConfig::Square {
                center,
                side_m,
                speed_mps,
                max_yaw_rate_deg_s,
            } => {
                let c = point(*center, "center")?;
                let h = length(*side_m, "side_m")? / 2.0;
                let pts = [(h, 0.0), (h, h), (-h, h), (-h, -h), (h, -h), (h, 0.0)]
                    .iter()
                    .map(|&(x, y)| c + Vector2::new(x, y))
                    .collect();
                Kind::Polyline(Polyline::new(
                    pts,
                    &[],
                    speed(*speed_mps)?,
                    None,
                    yaw_rate(*max_yaw_rate_deg_s)?,
                    true,
                    0.0,
                ))
            }
            PathConfig::Circle {
                center,
                radius_m,
                speed_mps,
            } => Kind::Circle {
                center: point(*center, "center")?,
                radius: length(*radius_m, "radius_m")?,
                speed: speed(*speed_mps)?,
            },
            PathConfig::Recorded { file } => Kind::Recorded(std::sync::Arc::new(
                RecordedPath::read(&directory.join(file)).map_err(PathError::Recorded)?,
            )),
        };
        Ok(Self { kind })
    }

    /// The pose at time `t` (seconds).
    pub fn pose_at(&self, t: f64) -> PlanarPose {
        match &self.kind {
            Kind::Static { position, heading } => PlanarPose {
                position: *position,
                heading: *heading,
            },
            Kind::Circle {
                center,
                radius,
                speed,
            } => {
                let theta = speed * t / radius;
                PlanarPose {
                    position: center + Vector2::new(theta.cos(), theta.sin()) * *radius,
                    heading: theta + std::f64::consts::FRAC_PI_2,
                }
            }
            Kind::Polyline(p) => p.pose_at(t),
            Kind::Recorded(r) => r.pose_at(t),
        }
    }

    /// Speed along the path at time `t`, m/s (0 when standing).
    pub fn speed_at(&self, t: f64) -> f64 {
        match &self.kind {
            Kind::Static { .. } => 0.0,
            Kind::Circle { speed, .. } => *speed,
            Kind::Polyline(p) => p.speed_at(t),
            Kind::Recorded(r) => r.speed_at(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj(c: PathConfig) -> Trajectory {
        Trajectory::new(&c).unwrap()
    }

    #[test]
    fn square_matches_the_paper() {
        let t = traj(PathConfig::Square {
            center: [0.0, 0.0],
            side_m: 5.0,
            speed_mps: 0.1,
            max_yaw_rate_deg_s: 90.0,
        });
        let at = |s: f64| t.pose_at(s / 0.1);
        assert!((at(0.0).position - Point2::new(2.5, 0.0)).norm() < 1e-12);
        // Its corners are rounded with R = v/ω = 0.2/π m: every arc is R(2 − π/2) shorter than the
        // corner it cuts, so the walker is that much further along than on the sharp square.
        let r = 0.2 / std::f64::consts::PI;
        let gain = r * (2.0 - std::f64::consts::FRAC_PI_2);
        assert!((at(2.5 - r).position - Point2::new(2.5, 2.5 - r)).norm() < 1e-12);
        assert!((at(12.5 - r - 2.0 * gain).position - Point2::new(-2.5, -2.5 + r)).norm() < 1e-9);
        assert!(
            (at(20.0 - 4.0 * gain).position - Point2::new(2.5, 0.0)).norm() < 1e-9,
            "loops after one lap"
        );
        // Facing follows the walking direction: +y on the first leg, −x on the top.
        assert!((at(1.0).heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((at(4.0).heading.abs() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn waypoints_walk_at_speed_and_stop() {
        let t = traj(PathConfig::Waypoints {
            dwell_s: Vec::new(),
            accel_mps2: None,
            points: vec![[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]],
            speed_mps: 1.0,
            looped: false,
            start_s: 1.0,
            max_yaw_rate_deg_s: 90.0,
        });
        assert_eq!(t.pose_at(0.5).position, Point2::new(0.0, 0.0));
        assert!((t.pose_at(3.0).position - Point2::new(2.0, 0.0)).norm() < 1e-12);
        // The 90° corner is a quarter circle of radius R = v/ω = 2/π m, tangent to both legs R from
        // the corner: walked at 1 m/s it takes R π/2 = 1 s. At t = 6 s (5 m walked): 3 − R on the first
        // leg, 1 m of arc, and the rest up the second leg from (3, R).
        let r = 2.0 / std::f64::consts::PI;
        let up = 5.0 - (3.0 - r) - 1.0;
        assert!((t.pose_at(6.0).position - Point2::new(3.0, r + up)).norm() < 1e-12);
        // Half-way round the arc: 45° from the centre (3 − R, R), heading 45°.
        let mid = t.pose_at(1.0 + (3.0 - r) + 0.5);
        assert!(
            (mid.position - Point2::new(3.0 - r + r * 0.5f64.sqrt(), r - r * 0.5f64.sqrt())).norm()
                < 1e-12
        );
        assert!((mid.heading - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        assert!((t.pose_at(100.0).position - Point2::new(3.0, 4.0)).norm() < 1e-12);
        assert_eq!(t.speed_at(100.0), 0.0);
        assert!((t.pose_at(100.0).heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn circle_has_constant_radius_and_tangent_heading() {
        let t = traj(PathConfig::Circle {
            center: [1.0, 2.0],
            radius_m: 2.5,
            speed_mps: 0.1,
        });
        for k in 0..100 {
            let p = t.pose_at(k as f64 * 3.7);
            assert!(((p.position - Point2::new(1.0, 2.0)).norm() - 2.5).abs() < 1e-12);
            let radial = p.position - Point2::new(1.0, 2.0);
            let facing = Vector2::new(p.heading.cos(), p.heading.sin());
            assert!(radial.dot(&facing).abs() < 1e-9);
        }
    }

    /// Heading and position stepped finely along `t`: the largest yaw rate (rad/s) and speed (m/s).
    fn fastest(t: &Trajectory, duration: f64) -> (f64, f64) {
        let dt = 1e-3;
        let (mut yaw, mut speed) = (0.0f64, 0.0f64);
        let mut prev = t.pose_at(0.0);
        for k in 1..(duration / dt) as usize {
            let p = t.pose_at(k as f64 * dt);
            let turn = (p.heading - prev.heading + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            yaw = yaw.max(turn.abs() / dt);
            speed = speed.max((p.position - prev.position).norm() / dt);
            prev = p;
        }
        (yaw, speed)
    }

    #[test]
    fn turns_never_exceed_the_yaw_rate_nor_the_speed() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..40 {
            let n = rng.random_range(2..7);
            let points: Vec<[f64; 2]> = (0..n)
                .map(|_| [rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)])
                .collect();
            let (speed, rate) = (rng.random_range(0.3..2.0), rng.random_range(30.0..180.0));
            let looped = case % 2 == 0;
            let t = traj(PathConfig::Waypoints {
                dwell_s: Vec::new(),
                accel_mps2: None,
                points: points.clone(),
                speed_mps: speed,
                looped,
                start_s: 0.0,
                max_yaw_rate_deg_s: rate,
            });
            let (yaw, fastest_speed) = fastest(&t, 60.0);
            assert!(
                yaw <= rate.to_radians() * 1.001,
                "case {case}: {yaw} rad/s > {rate}°/s"
            );
            assert!(
                fastest_speed <= speed * 1.001,
                "case {case}: {fastest_speed} m/s"
            );
            if !looped {
                let end = t.pose_at(1e6).position;
                let last = points[n - 1];
                assert!((end - Point2::new(last[0], last[1])).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn a_u_turn_is_a_turn_on_the_spot_at_the_yaw_rate() {
        let t = traj(PathConfig::Waypoints {
            dwell_s: Vec::new(),
            accel_mps2: None,
            points: vec![[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]],
            speed_mps: 1.0,
            looped: false,
            start_s: 0.0,
            max_yaw_rate_deg_s: 90.0,
        });
        // To the waypoint in 2 s, π on the spot at π/2 rad/s in 2 s, back in 2 s.
        assert!((t.pose_at(2.0).position - Point2::new(2.0, 0.0)).norm() < 1e-12);
        let half = t.pose_at(3.0);
        assert!((half.position - Point2::new(2.0, 0.0)).norm() < 1e-12);
        assert!((half.heading.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((t.pose_at(5.0).position - Point2::new(1.0, 0.0)).norm() < 1e-12);
        assert!((t.pose_at(5.0).heading.abs() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn bad_paths_are_refused() {
        let bad = |c| Trajectory::new(&c).unwrap_err();
        assert_eq!(
            bad(PathConfig::Circle {
                center: [0.0, 0.0],
                radius_m: -1.0,
                speed_mps: 1.0
            }),
            PathError::NotPositive("radius_m")
        );
        assert_eq!(
            bad(PathConfig::Waypoints {
                dwell_s: Vec::new(),
                accel_mps2: None,
                points: vec![[0.0, 0.0], [0.0, 0.0]],
                speed_mps: 1.0,
                looped: false,
                start_s: 0.0,
                max_yaw_rate_deg_s: 90.0,
            }),
            PathError::TooFewPoints
        );
        assert_eq!(
            bad(PathConfig::Waypoints {
                dwell_s: Vec::new(),
                accel_mps2: None,
                points: vec![[0.0, 0.0], [1.0, 0.0]],
                speed_mps: 0.0,
                looped: false,
                start_s: 0.0,
                max_yaw_rate_deg_s: 90.0,
            }),
            PathError::NotPositive("speed_mps")
        );
        assert_eq!(
            bad(PathConfig::Static {
                position: [f64::NAN, 0.0],
                heading_deg: 0.0
            }),
            PathError::NotFinite("position")
        );
    }

    /// A walker told to stand 2 s at a corner walks there at its speed, stands, turns on the spot at
    /// its yaw rate and walks on: the times follow from the lengths, speed, dwell and turn.
    #[test]
    fn a_dwell_stops_the_walker_at_its_point() {
        let t = traj(PathConfig::Waypoints {
            points: vec![[0.0, 0.0], [2.0, 0.0], [2.0, 3.0]],
            speed_mps: 1.0,
            looped: false,
            start_s: 0.0,
            max_yaw_rate_deg_s: 90.0,
            dwell_s: vec![0.0, 2.0],
            accel_mps2: None,
        });
        let at = |s: f64| t.pose_at(s);
        assert!((at(1.0).position - Point2::new(1.0, 0.0)).norm() < 1e-12);
        // 2 s to the corner, 2 s standing, 1 s turning 90° at 90°/s, then north at 1 m/s.
        for s in [2.0, 3.0, 3.99] {
            assert!(
                (at(s).position - Point2::new(2.0, 0.0)).norm() < 1e-12,
                "{s}"
            );
            assert!(at(s).heading.abs() < 1e-12, "{s}");
        }
        assert!((at(4.5).heading - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
        assert!((at(6.0).position - Point2::new(2.0, 1.0)).norm() < 1e-9);
        assert_eq!(t.speed_at(3.0), 0.0);
        assert!(
            Trajectory::new(&PathConfig::Waypoints {
                points: vec![[0.0, 0.0], [1.0, 0.0]],
                speed_mps: 1.0,
                looped: false,
                start_s: 0.0,
                max_yaw_rate_deg_s: 90.0,
                dwell_s: vec![-1.0],
                accel_mps2: None,
            })
            .is_err()
        );
    }

    /// With an acceleration the walker starts from rest and stops at rest at that rate: 10 m at
    /// 1 m/s and 1 m/s² take 1 s up (0.5 m), 9 s at pace and 1 s down, s = a·t²/2 on the ramps; a
    /// stretch too short for its pace peaks at √(a·L).
    #[test]
    fn an_accelerating_walker_follows_the_ramps_in_closed_form() {
        let walk = |points: Vec<[f64; 2]>| {
            traj(PathConfig::Waypoints {
                points,
                speed_mps: 1.0,
                looped: false,
                start_s: 0.0,
                max_yaw_rate_deg_s: 90.0,
                dwell_s: Vec::new(),
                accel_mps2: Some(1.0),
            })
        };
        let t = walk(vec![[0.0, 0.0], [10.0, 0.0]]);
        let x = |s: f64| t.pose_at(s).position.x;
        assert!((x(0.5) - 0.125).abs() < 1e-12);
        assert!((x(1.0) - 0.5).abs() < 1e-12);
        assert!((x(6.0) - 5.5).abs() < 1e-12);
        assert!((x(10.5) - (10.0 - 0.125)).abs() < 1e-12);
        assert!((x(11.0) - 10.0).abs() < 1e-12 && (x(20.0) - 10.0).abs() < 1e-12);
        assert!((t.speed_at(0.5) - 0.5).abs() < 1e-12 && (t.speed_at(5.0) - 1.0).abs() < 1e-12);
        let short = walk(vec![[0.0, 0.0], [0.5, 0.0]]);
        let peak = 0.5f64.sqrt();
        assert!((short.speed_at(peak) - peak).abs() < 1e-12);
        assert!((short.pose_at(peak).position.x - 0.25).abs() < 1e-12);
        assert!((short.pose_at(2.0 * peak).position.x - 0.5).abs() < 1e-12);
    }
}
