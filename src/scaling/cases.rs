//! The problems of the scaling study.
//!
//! * The step sweep: a bundled base problem with `N` steps. The step-length
//!   bounds scale with `N_base/N`, so that the same range of total times
//!   stays reachable (at N = 1000 the base's `h_min` would forbid the
//!   optimum's T; at N = 10 its `h_max` would).
//! * The arm sweep: planar serial arms of n ∈ {2, 3, 5, 7} links, generated
//!   by [`arm_text`] (one rule for every n, documented there), N fixed.

use serde::{Deserialize, Serialize};
use toml_edit::{value, DocumentMut};

use crate::ocp::TimeGrid;

/// Which sweep a case belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sweep {
    /// `N` varies.
    Steps,
    /// The arm's number of links varies.
    Dof,
}

/// One generated problem.
#[derive(Debug, Clone)]
pub struct Case {
    /// The problem's name (also its file stem).
    pub name: String,
    pub sweep: Sweep,
    /// `serial` or `parallel`.
    pub robot: String,
    pub dof: usize,
    pub steps: usize,
    /// The time grid the case sets (the grid study's), or `None` where it
    /// keeps its base's.
    pub grid: Option<TimeGrid>,
    /// The problem file.
    pub text: String,
}

/// The label of a time grid in case names and reports.
pub fn grid_label(grid: TimeGrid) -> &'static str {
    match grid {
        TimeGrid::Variable => "variable",
        TimeGrid::Uniform => "uniform",
    }
}

/// `case` on the time grid `grid`, named `<base>-<grid>-N<steps>`.
pub fn with_grid(case: Case, grid: TimeGrid) -> Result<Case, String> {
    let mut doc: DocumentMut = case
        .text
        .parse()
        .map_err(|e| format!("{}: {e}", case.name))?;
    doc["grid"]["time_grid"] = value(grid_label(grid));
    let name = match case.name.rsplit_once("-N") {
        Some((base, n)) => format!("{base}-{}-N{n}", grid_label(grid)),
        None => format!("{}-{}", case.name, grid_label(grid)),
    };
    doc["name"] = value(name.clone());
    Ok(Case {
        name,
        grid: Some(grid),
        text: doc.to_string(),
        ..case
    })
}

/// `base` (a problem file's text, `base_name` its name) with `steps` steps.
pub fn with_steps(base: &str, base_name: &str, steps: usize) -> Result<Case, String> {
    let mut doc: DocumentMut = base.parse().map_err(|e| format!("{base_name}: {e}"))?;
    let base_steps = doc["grid"]["steps"]
        .as_integer()
        .ok_or_else(|| format!("{base_name}: grid.steps is not an integer"))?;
    let factor = base_steps as f64 / steps as f64;
    for key in ["step_min", "step_max"] {
        let v = doc["limits"][key]
            .as_float()
            .ok_or_else(|| format!("{base_name}: limits.{key} is not a number"))?;
        doc["limits"][key] = value(v * factor);
    }
    doc["grid"]["steps"] = value(steps as i64);
    let name = format!("{base_name}-N{steps}");
    doc["name"] = value(name.clone());
    let robot = doc["robot"]["kind"]
        .as_str()
        .unwrap_or("serial")
        .to_string();
    let dof = if robot == "parallel" {
        2
    } else {
        doc["robot"]["lengths"].as_array().map_or(0, |a| a.len())
    };
    Ok(Case {
        name,
        sweep: Sweep::Steps,
        robot,
        dof,
        steps,
        grid: None,
        text: doc.to_string(),
    })
}

/// The planar arm of `n` links (n ≥ 2) on `steps` uniform steps.
///
/// The rule (the bundled 3R arm's proportions carried to any n):
/// * reach 2.25 m (the 3R arm's), link lengths `L_i ∝ 0.75^i`;
/// * masses 10 kg per metre of link; inertias `0.9 m² · m_i` (the 3R
///   arm's inertia-to-mass ratio, its motors' inertia seen through the gear);
/// * friction 0.6 N m s viscous and 0.5 N m Coulomb per joint, gear ratio 7,
///   vertical plane (g = 9.81);
/// * motor-torque limits `15 + 1.2 G_i / 7` N m, `G_i` the joint's largest
///   static gravity torque (the arm stretched horizontally), so that every
///   arm can hold itself with margin to move;
/// * |q̇| ≤ 2 rad/s, |v| ≤ 3 rad/s², `h ∈ [0.001, 0.1]·30/N` s, T ≤ 3 s;
/// * from rest at `q_S = (0, 60°/(n−1), …)` to rest at the joint target
///   `q_T = (50°, 40°/(n−1), …)` (a joint target: no inverse kinematics is
///   needed for any n; for n = 3 the start is the bundled arm's);
/// * the bundled arm's cost: `U = diag(1/τ_max²)`, `Q = diag(1/4)`,
///   `ι = 1`, `δ = 0.001`; a uniform grid and the cycloidal guess.
pub fn arm_text(n: usize, steps: usize) -> Case {
    let raw: Vec<f64> = (0..n).map(|i| 0.75f64.powi(i as i32)).collect();
    let total: f64 = raw.iter().sum();
    let lengths: Vec<f64> = raw.iter().map(|r| 2.25 * r / total).collect();
    let masses: Vec<f64> = lengths.iter().map(|l| 10.0 * l).collect();
    let inertias: Vec<f64> = masses.iter().map(|m| 0.9 * m).collect();
    // Static gravity torque at joint i with the arm horizontal: each link's
    // mass at its midpoint, the links beyond i at their distance from i.
    let effort: Vec<f64> = (0..n)
        .map(|i| {
            let mut arm = 0.0;
            let mut g = 0.0;
            for k in i..n {
                g += 9.81 * masses[k] * (arm + 0.5 * lengths[k]);
                arm += lengths[k];
            }
            ((15.0 + 1.2 * g / 7.0) * 10.0).round() / 10.0
        })
        .collect();
    let spread = |first: f64, rest: f64| -> Vec<f64> {
        (0..n)
            .map(|i| if i == 0 { first } else { rest / (n - 1) as f64 })
            .map(f64::to_radians)
            .collect()
    };
    let start = spread(0.0, 60.0);
    let target = spread(50.0, 40.0);
    let fmt = |v: &[f64]| -> String {
        let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!("[{}]", items.join(", "))
    };
    let same = |x: f64| vec![x; n];
    let weights: Vec<f64> = effort.iter().map(|t| 1.0 / (t * t)).collect();
    let name = format!("arm{n}-N{steps}");
    let text = format!(
        r#"# {name}: a planar {n}-link arm generated by `trajbench scale` (see src/scaling/cases.rs for the rule).
name = "{name}"
description = "planar {n}-link arm of the scaling study, joint-space target, uniform grid of {steps} steps"

[robot]
kind = "serial"
lengths = {lengths}
masses = {masses}
inertias = {inertias}
viscous_friction = {viscous}
coulomb_friction = {coulomb}
coulomb_smoothing = 0.01
gravity = 9.81
gear_ratio = {gear}

[task]
start = {start}
target_joints = {target}

[grid]
steps = {steps}
time_grid = "uniform"
quadrature = "trapezoid"

[limits]
effort_max = {effort}
rate_max = {rate}
acceleration_max = {acc}
step_min = {hmin:?}
step_max = {hmax:?}
total_time_max = 3.0

[cost]
effort_weights = {weights}
rate_weights = {rw}
time_weight = 1.0
singularity_weight = 0.001

[initial_guess]
profile = "cycloidal"
"#,
        lengths = fmt(&lengths),
        masses = fmt(&masses),
        inertias = fmt(&inertias),
        viscous = fmt(&same(0.6)),
        coulomb = fmt(&same(0.5)),
        gear = fmt(&same(7.0)),
        start = fmt(&start),
        target = fmt(&target),
        effort = fmt(&effort),
        rate = fmt(&same(2.0)),
        acc = fmt(&same(3.0)),
        hmin = 0.001 * 30.0 / steps as f64,
        hmax = 0.1 * 30.0 / steps as f64,
        weights = fmt(&weights),
        rw = fmt(&same(0.25)),
    );
    Case {
        name,
        sweep: Sweep::Dof,
        robot: "serial".into(),
        dof: n,
        steps,
        grid: None,
        text,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every generated arm is a valid problem (reachable, holdable).
    #[test]
    fn generated_arms_are_valid_problems() {
        for n in [2, 3, 5, 7] {
            let c = arm_text(n, 30);
            let p = crate::problem::parse(&c.text, &c.name, &c.name)
                .unwrap_or_else(|e| panic!("{e}\n{}", c.text));
            assert_eq!(p.robot.dof(), n);
        }
    }

    #[test]
    fn a_step_case_scales_the_step_bounds() {
        let base = "name = \"b\"\n[robot]\nkind = \"parallel\"\n[grid]\nsteps = 30\n[limits]\nstep_min = 0.005\nstep_max = 0.7\n";
        let c = with_steps(base, "b", 300).unwrap();
        assert!(c.text.contains("steps = 300"), "{}", c.text);
        let doc: DocumentMut = c.text.parse().unwrap();
        assert!((doc["limits"]["step_max"].as_float().unwrap() - 0.07).abs() < 1e-15);
        assert_eq!(c.name, "b-N300");
        let u = with_grid(c, TimeGrid::Uniform).unwrap();
        assert_eq!(u.name, "b-uniform-N300");
        let doc: DocumentMut = u.text.parse().unwrap();
        assert_eq!(doc["grid"]["time_grid"].as_str(), Some("uniform"));
        assert_eq!(doc["name"].as_str(), Some("b-uniform-N300"));
    }
}
