//! Initial guesses (docs/formulation.md §3): a kinematic profile of duration `T`
//! from the start to a goal posture, sampled at `t_k = kT/N`, turned into
//! controls `v_k = (q̇(t_{k+1}) − q̇(t_k)) / h_k` with `h_k = T/N` clipped into
//! `[h_min, h_max]`, so that the rollout reproduces the sampled velocities.

use std::f64::consts::PI;

use super::{GuessProfile, GuessSpec, Problem};

/// Step controls: accelerations `v` (row-major `N × n`) and step lengths `h`.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    pub v: Vec<f64>,
    pub h: Vec<f64>,
}

/// The minimum-time cycloid duration (T5.A9–A10):
/// `T = max_j max(2|Δq_j|/q̇_max, sqrt(2π|Δq_j|/q̈_max), (4π²|Δq_j|/q⃛_max)^(1/3))`,
/// each term only where its limit is given. `None` if no limit is given.
pub fn cycloid_duration(
    delta: &[f64],
    rate_max: Option<&[f64]>,
    accel_max: Option<&[f64]>,
    jerk_max: Option<&[f64]>,
) -> Option<f64> {
    if rate_max.is_none() && accel_max.is_none() && jerk_max.is_none() {
        return None;
    }
    let mut t: f64 = 0.0;
    for (j, d) in delta.iter().map(|d| d.abs()).enumerate() {
        if let Some(r) = rate_max {
            t = t.max(2.0 * d / r[j]);
        }
        if let Some(a) = accel_max {
            t = t.max((2.0 * PI * d / a[j]).sqrt());
        }
        if let Some(k) = jerk_max {
            t = t.max((4.0 * PI * PI * d / k[j]).cbrt());
        }
    }
    Some(t)
}

/// The duration of a trapezoidal speed profile over `distance` with cruise
/// `speed` and `acceleration` (triangular when the cruise is not reached).
pub fn trapezoid_duration(distance: f64, speed: f64, acceleration: f64) -> f64 {
    if distance * acceleration >= speed * speed {
        distance / speed + speed / acceleration
    } else {
        2.0 * (distance / acceleration).sqrt()
    }
}

/// The acceleration phase `t_a` of a trapezoidal profile over `distance`
/// (shorter than `speed/acceleration` when the cruise is not reached).
fn trapezoid_ramp(distance: f64, speed: f64, acceleration: f64) -> f64 {
    if distance * acceleration >= speed * speed {
        speed / acceleration
    } else {
        (distance / acceleration).sqrt()
    }
}

/// Path speed `ṡ(t)` of the trapezoidal profile of duration `T`.
fn trapezoid_speed(t: f64, total: f64, distance: f64, speed: f64, acceleration: f64) -> f64 {
    let ta = trapezoid_ramp(distance, speed, acceleration);
    let vmax = acceleration * ta;
    if t <= 0.0 || t >= total {
        0.0
    } else if t < ta {
        acceleration * t
    } else if t > total - ta {
        acceleration * (total - t)
    } else {
        vmax
    }
}

impl GuessSpec {
    /// `‖goal − start‖`, the length of the straight line.
    fn distance(&self, start: &[f64]) -> f64 {
        self.goal
            .iter()
            .zip(start)
            .map(|(g, s)| (g - s) * (g - s))
            .sum::<f64>()
            .sqrt()
    }

    /// The profile's velocity `q̇(t)` written into `out`.
    pub fn velocity(&self, start: &[f64], t: f64, out: &mut [f64]) {
        let total = self.duration;
        match self.profile {
            GuessProfile::Cycloidal => {
                let s = (t / total).clamp(0.0, 1.0);
                for (j, o) in out.iter_mut().enumerate() {
                    *o = (self.goal[j] - start[j]) / total * (1.0 - (2.0 * PI * s).cos());
                }
            }
            GuessProfile::Trapezoidal => {
                let d = self.distance(start);
                let sd = if d > 0.0 {
                    trapezoid_speed(t, total, d, self.speed, self.acceleration)
                } else {
                    0.0
                };
                for (j, o) in out.iter_mut().enumerate() {
                    *o = if d > 0.0 {
                        (self.goal[j] - start[j]) / d * sd
                    } else {
                        0.0
                    };
                }
            }
        }
    }

    /// The profile's position `q(t)` (for reports and tests).
    pub fn position(&self, start: &[f64], t: f64, out: &mut [f64]) {
        let s = (t / self.duration).clamp(0.0, 1.0);
        match self.profile {
            GuessProfile::Cycloidal => {
                let f = s - (2.0 * PI * s).sin() / (2.0 * PI);
                for (j, o) in out.iter_mut().enumerate() {
                    *o = start[j] + (self.goal[j] - start[j]) * f;
                }
            }
            GuessProfile::Trapezoidal => {
                // Integrate ṡ exactly: the profile is piecewise linear in t.
                let d = self.distance(start);
                let (a, total) = (self.acceleration, self.duration);
                let ta = trapezoid_ramp(d, self.speed, a);
                let t = t.clamp(0.0, total);
                let vmax = a * ta;
                let dist = if t < ta {
                    0.5 * a * t * t
                } else if t <= total - ta {
                    0.5 * a * ta * ta + vmax * (t - ta)
                } else {
                    d - 0.5 * a * (total - t) * (total - t)
                };
                for (j, o) in out.iter_mut().enumerate() {
                    *o = if d > 0.0 {
                        start[j] + (self.goal[j] - start[j]) / d * dist
                    } else {
                        start[j]
                    };
                }
            }
        }
    }
}

/// The controls of the initial guess of `problem` (docs/formulation.md §3).
pub fn initial_controls(problem: &Problem) -> Controls {
    let n = problem.robot.dof();
    let steps = problem.grid.steps;
    let spec = &problem.guess;
    let dt = spec.duration / steps as f64;
    let h = dt.clamp(problem.limits.step.min, problem.limits.step.max);
    let mut v = vec![0.0; steps * n];
    let mut qd0 = vec![0.0; n];
    let mut qd1 = vec![0.0; n];
    spec.velocity(&problem.task.start, 0.0, &mut qd0);
    for k in 0..steps {
        spec.velocity(&problem.task.start, (k + 1) as f64 * dt, &mut qd1);
        for j in 0..n {
            v[k * n + j] = (qd1[j] - qd0[j]) / h;
        }
        std::mem::swap(&mut qd0, &mut qd1);
    }
    Controls {
        v,
        h: vec![h; steps],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycloid_duration_of_the_seed_arm() {
        // docs/formulation.md §6: Δq_2 = −103.51° dominates, sqrt(2π·1.8066/3) ≈ 1.945 s.
        let delta = [
            70.99f64.to_radians(),
            (-73.51f64 - 30.0).to_radians(),
            (62.52f64 - 30.0).to_radians(),
        ];
        let t = cycloid_duration(&delta, Some(&[2.0; 3]), Some(&[3.0; 3]), None).unwrap();
        assert!((t - 1.945).abs() < 2e-3, "{t}");
        assert!(cycloid_duration(&delta, None, None, None).is_none());
    }

    #[test]
    fn trapezoid_duration_of_the_seed_line() {
        let d = (1.4f64.powi(2) + 0.6f64.powi(2)).sqrt();
        assert!((trapezoid_duration(d, 0.2, 2.0) - 7.716).abs() < 1e-3);
        // Triangular: cruise speed not reached.
        assert!((trapezoid_duration(0.01, 0.2, 2.0) - 2.0 * (0.005f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn trapezoid_position_is_the_integral_of_velocity() {
        let spec = GuessSpec {
            profile: GuessProfile::Trapezoidal,
            goal: vec![0.7, -1.6],
            duration: trapezoid_duration((1.4f64.powi(2) + 0.36).sqrt(), 0.2, 2.0),
            speed: 0.2,
            acceleration: 2.0,
        };
        let start = [-0.7, -1.0];
        let (mut p, mut v) = ([0.0; 2], [0.0; 2]);
        let mut integ = start;
        let dt = 1e-5;
        let steps = (spec.duration / dt).round() as usize;
        for k in 0..steps {
            spec.velocity(&start, (k as f64 + 0.5) * dt, &mut v);
            integ[0] += v[0] * dt;
            integ[1] += v[1] * dt;
        }
        spec.position(&start, spec.duration, &mut p);
        assert!((p[0] - 0.7).abs() < 1e-12 && (p[1] + 1.6).abs() < 1e-12);
        assert!((integ[0] - 0.7).abs() < 1e-4 && (integ[1] + 1.6).abs() < 1e-4);
    }
}
