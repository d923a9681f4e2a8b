//! A waypoint path as timed pieces: straight legs (from and to rest at a bounded acceleration where
//! the walker starts, stops and ends), the circular arcs of radius v/ω that round its corners at the
//! yaw-rate bound ω, and turns on the spot where an arc would need more than half of a leg.

use super::trajectory::PlanarPose;
use nalgebra::{Point2, Vector2};

/// A waypoint path as timed pieces: straight legs and the arcs that round its corners.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Polyline {
    pieces: Vec<Piece>,
    /// Start time of each piece from the start of the walk, s.
    starts: Vec<f64>,
    /// Time of one pass, s.
    duration: f64,
    looped: bool,
    start: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// From `from` along the unit vector `dir`, starting at `speed` and changing it by `accel`
    /// (m/s², 0 for a constant pace), for `duration`.
    Line {
        from: Point2<f64>,
        dir: Vector2<f64>,
        speed: f64,
        accel: f64,
        duration: f64,
    },
    /// Around `center` at `radius`, from angle `angle0` turning by `sweep` (signed: + is
    /// counter-clockwise) at `speed`.
    Arc {
        center: Point2<f64>,
        radius: f64,
        angle0: f64,
        sweep: f64,
        speed: f64,
        duration: f64,
    },
    /// Standing at `at`, turning from `heading0` by `sweep` (signed) at `rate` rad/s.
    Spin {
        at: Point2<f64>,
        heading0: f64,
        sweep: f64,
        duration: f64,
    },
}

impl Piece {
    fn duration(&self) -> f64 {
        match self {
            Self::Line { duration, .. }
            | Self::Arc { duration, .. }
            | Self::Spin { duration, .. } => *duration,
        }
    }

    /// The speed `tau` seconds into the piece.
    fn speed_at(&self, tau: f64) -> f64 {
        match *self {
            Self::Line { speed, accel, .. } => speed + accel * tau.clamp(0.0, self.duration()),
            Self::Arc { speed, .. } => speed,
            Self::Spin { .. } => 0.0,
        }
    }

    /// The pose `tau` seconds into the piece (clamped to it).
    fn pose_at(&self, tau: f64) -> PlanarPose {
        let tau = tau.clamp(0.0, self.duration());
        match *self {
            Self::Line {
                from,
                dir,
                speed,
                accel,
                ..
            } => PlanarPose {
                position: from + dir * (speed * tau + 0.5 * accel * tau * tau),
                heading: dir.y.atan2(dir.x),
            },
            Self::Arc {
                center,
                radius,
                angle0,
                sweep,
                duration,
                ..
            } => {
                let f = if duration > 0.0 { tau / duration } else { 1.0 };
                let a = angle0 + sweep * f;
                let side = sweep.signum() * std::f64::consts::FRAC_PI_2;
                PlanarPose {
                    position: center + Vector2::new(a.cos(), a.sin()) * radius,
                    heading: a + side,
                }
            }
            Self::Spin {
                at,
                heading0,
                sweep,
                duration,
            } => {
                let f = if duration > 0.0 { tau / duration } else { 1.0 };
                PlanarPose {
                    position: at,
                    heading: heading0 + sweep * f,
                }
            }
        }
    }
}

/// The pieces of a straight stretch of `length` from `from` along `dir` at `speed`: from rest and to
/// rest at `accel` where `rest` says so (reaching only the speed the stretch allows), else at `speed`.
fn straight(
    pieces: &mut Vec<Piece>,
    from: Point2<f64>,
    dir: Vector2<f64>,
    length: f64,
    speed: f64,
    accel: f64,
    rest: (bool, bool),
) {
    let ramps = f64::from(u8::from(rest.0) + u8::from(rest.1));
    if ramps == 0.0 || !(accel > 0.0) {
        pieces.push(Piece::Line {
            from,
            dir,
            speed,
            accel: 0.0,
            duration: length / speed,
        });
        return;
    }
    // The top speed: `speed`, or what `length` allows when the ramps take all of it.
    let top = speed.min((2.0 * accel * length / ramps).sqrt());
    let ramp_m = top * top / (2.0 * accel);
    let cruise_m = (length - ramps * ramp_m).max(0.0);
    let mut at = from;
    let mut push = |v0: f64, a: f64, duration: f64, advance: f64| {
        pieces.push(Piece::Line {
            from: at,
            dir,
            speed: v0,
            accel: a,
            duration,
        });
        at += dir * advance;
    };
    if rest.0 {
        push(0.0, accel, top / accel, ramp_m);
    }
    if cruise_m > 0.0 {
        push(top, 0.0, cruise_m / top, cruise_m);
    }
    if rest.1 {
        push(top, -accel, top / accel, ramp_m);
    }
}

/// Turn angles below this are straight on, rad.
const STRAIGHT_RAD: f64 = 1e-9;

impl Polyline {
    /// `points` (consecutive ones distinct; a looped path's last point is its first) walked at `speed`,
    /// turning at most at `yaw_rate` rad/s.
    /// `dwell[k]`: seconds standing at point `k` (a looped path's last point stands for its first).
    ///
    /// With `accel` (m/s²) the walker speeds up from rest and slows down to rest at that rate where
    /// it starts, stops (a dwell, a turn on the spot) and ends; without, its pace changes at once.
    pub(super) fn new(
        points: Vec<Point2<f64>>,
        dwell: &[f64],
        speed: f64,
        accel: Option<f64>,
        yaw_rate: f64,
        looped: bool,
        start: f64,
    ) -> Self {
        let legs: Vec<(Point2<f64>, Vector2<f64>, f64)> = points
            .windows(2)
            .map(|w| {
                let v = w[1] - w[0];
                (w[0], v / v.norm(), v.norm())
            })
            .collect();
        let m = legs.len();
        let dwell_at = |k: usize| -> f64 {
            let k = if looped && k == m { 0 } else { k };
            dwell.get(k).copied().unwrap_or(0.0)
        };
        // Corner k joins leg k−1 to leg k: interior points, and a looped path's start.
        let corner = |k: usize| -> Option<(f64, f64, f64)> {
            let (before, after) = match (k, looped) {
                (0, false) => return None,
                (0, true) => (legs[m - 1], legs[0]),
                (k, _) if k >= m => return None,
                (k, _) => (legs[k - 1], legs[k]),
            };
            let (u, w) = (before.1, after.1);
            let phi = (u.x * w.y - u.y * w.x).atan2(u.dot(&w));
            if phi.abs() < STRAIGHT_RAD {
                return None;
            }
            if dwell_at(k) > 0.0 {
                // A walker that stops there turns on the spot.
                return Some((phi, 0.0, 0.0));
            }
            // Tangent distance of the arc of radius v/ω; 0 (a turn on the spot) when it does not fit.
            let radius = speed / yaw_rate;
            let d = radius * (phi.abs() / 2.0).tan();
            Some(if d <= 0.5 * before.2.min(after.2) {
                (phi, d, radius)
            } else {
                (phi, 0.0, 0.0)
            })
        };
        let corners: Vec<Option<(f64, f64, f64)>> = (0..m).map(corner).collect();
        let cut = |k: usize| corners.get(k).copied().flatten().map_or(0.0, |c| c.1);
        let mut pieces = Vec::with_capacity(2 * m);
        for (j, &(a, u, len)) in legs.iter().enumerate() {
            let (d0, d1) = (
                cut(j),
                if j + 1 < m {
                    cut(j + 1)
                } else {
                    if looped { cut(0) } else { 0.0 }
                },
            );
            let from = a + u * d0;
            // At rest at a leg's end: a dwell there, a turn on the spot, or the end of the walk.
            let stops_at = |k: usize| {
                dwell_at(k) > 0.0
                    || corners
                        .get(if looped && k == m { 0 } else { k })
                        .copied()
                        .flatten()
                        .is_some_and(|c| c.2 <= 0.0)
            };
            let (rest0, rest1) = match accel {
                None => (false, false),
                Some(_) => (
                    (j == 0 && !looped) || stops_at(j),
                    (j + 1 == m && !looped) || stops_at(j + 1),
                ),
            };
            straight(
                &mut pieces,
                from,
                u,
                (len - d0 - d1).max(0.0),
                speed,
                accel.unwrap_or(0.0),
                (rest0, rest1),
            );
            let next = if j + 1 < m {
                Some(j + 1)
            } else {
                looped.then_some(0)
            };
            if next.is_some() && dwell_at(j + 1) > 0.0 {
                pieces.push(Piece::Spin {
                    at: a + u * len,
                    heading0: u.y.atan2(u.x),
                    sweep: 0.0,
                    duration: dwell_at(j + 1),
                });
            }
            match next.and_then(|k| corners[k]) {
                Some((phi, _, radius)) if radius <= 0.0 => pieces.push(Piece::Spin {
                    at: a + u * len,
                    heading0: u.y.atan2(u.x),
                    sweep: phi,
                    duration: phi.abs() / yaw_rate,
                }),
                Some((phi, d, radius)) => {
                    let tangent = a + u * (len - d);
                    let left = Vector2::new(-u.y, u.x) * phi.signum();
                    let center = tangent + left * radius;
                    let r0 = tangent - center;
                    pieces.push(Piece::Arc {
                        center,
                        radius,
                        angle0: r0.y.atan2(r0.x),
                        sweep: phi,
                        speed,
                        duration: radius * phi.abs() / speed,
                    });
                }
                None => {}
            }
        }
        let mut starts = Vec::with_capacity(pieces.len());
        let mut t = 0.0;
        for p in &pieces {
            starts.push(t);
            t += p.duration();
        }
        Self {
            pieces,
            starts,
            duration: t,
            looped,
            start,
        }
    }

    /// The piece at walk time `tau` and the time into it.
    fn piece_at(&self, tau: f64) -> (&Piece, f64) {
        let tau = if self.looped && self.duration > 0.0 {
            tau.rem_euclid(self.duration)
        } else {
            tau.clamp(0.0, self.duration)
        };
        let i = self
            .starts
            .partition_point(|s| *s <= tau)
            .saturating_sub(1)
            .min(self.pieces.len() - 1);
        (&self.pieces[i], tau - self.starts[i])
    }

    pub(super) fn pose_at(&self, t: f64) -> PlanarPose {
        let (piece, tau) = self.piece_at((t - self.start).max(0.0));
        piece.pose_at(tau)
    }

    pub(super) fn speed_at(&self, t: f64) -> f64 {
        let tau = t - self.start;
        if tau < 0.0 || (!self.looped && tau >= self.duration) {
            return 0.0;
        }
        let (piece, into) = self.piece_at(tau);
        piece.speed_at(into)
    }
}
