//! The robot models against independent references (Pinocchio for the arm,
//! the symbolic derivation for the manipulator) and against the structural
//! properties every rigid-body model has.

mod common;

use common::{floats, reference};
use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;
use serde_json::Value;
use trajbench::robot::{ParallelManipulator, Robot, SerialArm};

fn matf(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(floats).collect()
}

fn assert_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol * w.abs().max(1.0),
            "{what}[{i}]: got {g}, want {w}"
        );
    }
}

fn arm(params: &Value, g: f64) -> SerialArm {
    let n = floats(&params["L"]).len();
    SerialArm {
        lengths: floats(&params["L"]),
        masses: floats(&params["m"]),
        inertias: floats(&params["I"]),
        viscous_friction: floats(&params["Fv"]),
        coulomb_friction: floats(&params["Fc"]),
        coulomb_smoothing: 0.01,
        gravity: g,
        gear_ratio: vec![1.0; n],
        rotor_inertia: vec![0.0; n],
        rotor_damping: vec![0.0; n],
    }
}

fn pkm(gravity: f64) -> ParallelManipulator {
    let d = reference("pkm_test_vectors.json");
    ParallelManipulator {
        platform_radius: d["geometry"]["r"].as_f64().unwrap(),
        base_radius: d["geometry"]["R"].as_f64().unwrap(),
        leg_length: d["geometry"]["L"].as_f64().unwrap(),
        platform_mass: d["params"]["mp"].as_f64().unwrap(),
        slider_mass: d["params"]["ms"].as_f64().unwrap(),
        leg_mass: d["params"]["ml"].as_f64().unwrap(),
        gravity,
    }
}

/// A direct-drive arm with the given links and the same friction at every
/// joint.
fn planar_arm(lengths: Vec<f64>, masses: Vec<f64>, inertias: Vec<f64>) -> SerialArm {
    let n = lengths.len();
    SerialArm {
        lengths,
        masses,
        inertias,
        viscous_friction: vec![0.5; n],
        coulomb_friction: vec![0.2; n],
        coulomb_smoothing: 0.01,
        gravity: 9.81,
        gear_ratio: vec![1.0; n],
        rotor_inertia: vec![0.0; n],
        rotor_damping: vec![0.0; n],
    }
}

/// A 5-link arm with unequal links, to check that nothing assumes n = 3.
fn arm5() -> SerialArm {
    planar_arm(
        vec![0.9, 0.7, 0.5, 0.4, 0.3],
        vec![9.0, 7.0, 5.0, 3.0, 1.5],
        vec![0.8, 0.5, 0.2, 0.1, 0.05],
    )
}

/// A 10-link arm: more links than the inverse dynamics keeps on the stack
/// (8), so that its other path is checked too.
fn arm10() -> SerialArm {
    planar_arm(
        vec![0.6, 0.55, 0.5, 0.45, 0.4, 0.35, 0.3, 0.25, 0.2, 0.15],
        vec![6.0, 5.5, 5.0, 4.5, 4.0, 3.5, 3.0, 2.5, 2.0, 1.5],
        vec![0.3, 0.25, 0.2, 0.15, 0.12, 0.1, 0.08, 0.06, 0.04, 0.02],
    )
}

fn gf(robot: &Robot, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; robot.dof()];
    robot.generalized_force(q, qd, qdd, false, &mut out);
    out
}

#[test]
fn serial_arm_matches_pinocchio() {
    let d = reference("rrr_test_vectors.json");
    for (set, s) in d["sets"].as_object().unwrap() {
        let g = s["g"].as_f64().unwrap();
        let a = arm(&s["params"], g);
        let a0 = arm(&s["params"], 0.0);
        let robot = Robot::Serial(a.clone());
        for v in s["vectors"].as_array().unwrap() {
            let (q, qd, qdd) = (floats(&v["q"]), floats(&v["qd"]), floats(&v["qdd"]));
            let mut tau = vec![0.0; 3];
            a.rigid_body_torque(&q, &qd, &qdd, true, &mut tau);
            assert_close(
                &format!("{set} tau_rnea"),
                &tau,
                &floats(&v["tau_rnea"]),
                1e-9,
            );
            a0.rigid_body_torque(&q, &qd, &qdd, true, &mut tau);
            assert_close(
                &format!("{set} tau_rnea_g0"),
                &tau,
                &floats(&v["tau_rnea_g0"]),
                1e-9,
            );
            // Coulomb sign smoothed by tanh(q̇/0.01): identical to sgn for |q̇| ≥ 0.5.
            a.joint_torque(&q, &qd, &qdd, true, &mut tau);
            assert_close(
                &format!("{set} tau_total"),
                &tau,
                &floats(&v["tau_total"]),
                1e-9,
            );
            let zero = [0.0; 3];
            assert_close(
                &format!("{set} G"),
                &gf(&robot, &q, &zero, &zero),
                &floats(&v["G"]),
                1e-9,
            );
            let cqd: Vec<f64> = gf(&robot, &q, &qd, &zero)
                .iter()
                .zip(gf(&robot, &q, &zero, &zero))
                .map(|(a, b)| a - b)
                .collect();
            assert_close(&format!("{set} Cqd"), &cqd, &floats(&v["Cqd"]), 1e-9);
            assert_close(
                &format!("{set} M"),
                &robot.mass_matrix(&q),
                &matf(&v["M"]),
                1e-9,
            );
            assert_close(
                &format!("{set} tip"),
                &robot.end_effector(&q),
                &floats(&v["tip"]),
                1e-12,
            );
        }
    }
}

#[test]
fn parallel_manipulator_matches_symbolic_model() {
    let d = reference("pkm_test_vectors.json");
    let p = pkm(9.81);
    let robot = Robot::Parallel(p.clone());
    let robot0 = Robot::Parallel(pkm(0.0));
    for v in d["vectors"].as_array().unwrap() {
        let (q, qd, qdd) = (floats(&v["p"]), floats(&v["pd"]), floats(&v["pdd"]));
        let e = &v["exact"];
        assert_close(
            "y_sliders",
            &p.slider_positions(&q),
            &floats(&e["y_sliders"]),
            1e-12,
        );
        let mut yd = [0.0; 2];
        robot.actuator_rates(&q, &qd, &mut yd);
        assert_close("yd_sliders", &yd, &floats(&e["yd_sliders"]), 1e-12);
        // ÿ = d/dt (J ṗ): propagate (q, q̇) along (q̇, q̈) with dual numbers.
        let qdual: Vec<Dual64> = (0..2).map(|i| Dual64::new(q[i], qd[i])).collect();
        let qddual: Vec<Dual64> = (0..2).map(|i| Dual64::new(qd[i], qdd[i])).collect();
        let mut ydd = [Dual64::from(0.0); 2];
        robot.actuator_rates(&qdual, &qddual, &mut ydd);
        assert_close(
            "ydd_sliders",
            &[ydd[0].eps, ydd[1].eps],
            &floats(&e["ydd_sliders"]),
            1e-12,
        );
        // J: columns are the rates of unit platform velocities.
        let mut j = vec![0.0; 4];
        for col in 0..2 {
            let mut u = [0.0; 2];
            u[col] = 1.0;
            robot.actuator_rates(&q, &u, &mut yd);
            j[col] = yd[0];
            j[2 + col] = yd[1];
        }
        assert_close("J", &j, &matf(&e["J"]), 1e-12);
        let zero = [0.0; 2];
        assert_close("M", &robot.mass_matrix(&q), &matf(&e["M"]), 1e-9);
        let g = gf(&robot, &q, &zero, &zero);
        assert_close("G", &g, &floats(&e["G"]), 1e-9);
        let cpd: Vec<f64> = gf(&robot, &q, &qd, &zero)
            .iter()
            .zip(&g)
            .map(|(a, b)| a - b)
            .collect();
        assert_close("Cpd", &cpd, &floats(&e["Cpd"]), 1e-9);
        assert_close("F", &gf(&robot, &q, &qd, &qdd), &floats(&e["F"]), 1e-9);
        let mut tau = [0.0; 2];
        robot.inverse_dynamics(&q, &qd, &qdd, &mut tau);
        assert_close("tau", &tau, &floats(&e["tau"]), 1e-9);
        robot0.inverse_dynamics(&q, &qd, &qdd, &mut tau);
        assert_close("tau_g0", &tau, &floats(&e["tau_g0"]), 1e-9);
    }
}

/// Configurations and velocities inside each robot's domain.
fn samples(robot: &Robot) -> Vec<(Vec<f64>, Vec<f64>)> {
    let n = robot.dof();
    let mut out = Vec::new();
    for k in 0..6 {
        let t = k as f64;
        let (q, qd) = match robot {
            Robot::Serial(_) => (
                (0..n)
                    .map(|i| (0.7 * t + 1.3 * i as f64).sin() * 1.4)
                    .collect(),
                (0..n)
                    .map(|i| (0.4 * t - 0.9 * i as f64).cos() * 1.5)
                    .collect(),
            ),
            Robot::Parallel(_) => (
                vec![0.6 * (0.8 * t).sin(), -1.2 + 0.4 * (1.1 * t).cos()],
                vec![0.3 * (0.5 * t).cos(), -0.2 * (0.9 * t).sin()],
            ),
        };
        out.push((q, qd));
    }
    out
}

fn robots() -> Vec<(&'static str, Robot)> {
    let d = reference("rrr_test_vectors.json");
    let s = &d["sets"]["table5_1"];
    let mut arm2 = arm5();
    for v in [
        &mut arm2.lengths,
        &mut arm2.masses,
        &mut arm2.inertias,
        &mut arm2.viscous_friction,
        &mut arm2.coulomb_friction,
        &mut arm2.gear_ratio,
        &mut arm2.rotor_inertia,
        &mut arm2.rotor_damping,
    ] {
        v.truncate(2);
    }
    vec![
        ("arm3", Robot::Serial(arm(&s["params"], 9.81))),
        ("arm2", Robot::Serial(arm2)),
        ("arm5", Robot::Serial(arm5())),
        ("arm10", Robot::Serial(arm10())),
        ("pkm", Robot::Parallel(pkm(9.81))),
    ]
}

fn dual_q(q: &[f64], dir: &[f64]) -> Vec<Dual64> {
    q.iter()
        .zip(dir)
        .map(|(&a, &b)| Dual64::new(a, b))
        .collect()
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for (name, robot) in robots() {
        let n = robot.dof();
        for (q, _) in samples(&robot) {
            let m = DMatrix::from_row_slice(n, n, &robot.mass_matrix(&q));
            assert!(
                (&m - m.transpose()).amax() < 1e-10 * m.amax(),
                "{name}: M not symmetric"
            );
            let eig = m.symmetric_eigen().eigenvalues;
            assert!(
                eig.min() > 0.0,
                "{name}: M not positive definite at {q:?}: {eig}"
            );
        }
    }
}

/// `Ṁ − 2C` is skew-symmetric for the Christoffel `C`, and that `C` gives the
/// model's own Coriolis force `C q̇ = ID(q, q̇, 0) − G`.
#[test]
fn coriolis_is_consistent_with_mass_matrix_and_mdot_minus_2c_is_skew() {
    for (name, robot) in robots() {
        let n = robot.dof();
        for (q, qd) in samples(&robot) {
            // ∂M/∂q_k by dual numbers.
            let dm: Vec<Vec<f64>> = (0..n)
                .map(|k| {
                    let mut e = vec![0.0; n];
                    e[k] = 1.0;
                    robot
                        .mass_matrix(&dual_q(&q, &e))
                        .iter()
                        .map(|x| x.eps)
                        .collect()
                })
                .collect();
            let mdot: Vec<f64> = robot
                .mass_matrix(&dual_q(&q, &qd))
                .iter()
                .map(|x| x.eps)
                .collect();
            let mut cmat = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    for k in 0..n {
                        let cijk = 0.5 * (dm[k][i * n + j] + dm[j][i * n + k] - dm[i][j * n + k]);
                        cmat[i * n + j] += cijk * qd[k];
                    }
                }
            }
            let zero = vec![0.0; n];
            let bias = gf(&robot, &q, &qd, &zero);
            let g = gf(&robot, &q, &zero, &zero);
            for i in 0..n {
                let cq: f64 = (0..n).map(|j| cmat[i * n + j] * qd[j]).sum();
                let want = bias[i] - g[i];
                assert!(
                    (cq - want).abs() < 1e-9 * want.abs().max(1.0),
                    "{name}: (C q̇)_{i} = {cq} vs {want}"
                );
                for j in 0..n {
                    let s_ij = mdot[i * n + j] - 2.0 * cmat[i * n + j];
                    let s_ji = mdot[j * n + i] - 2.0 * cmat[j * n + i];
                    assert!(
                        (s_ij + s_ji).abs() < 1e-9,
                        "{name}: Ṁ − 2C not skew at ({i},{j})"
                    );
                }
            }
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_potential_energy() {
    for (name, robot) in robots() {
        let n = robot.dof();
        let zero = vec![0.0; n];
        for (q, _) in samples(&robot) {
            let g = gf(&robot, &q, &zero, &zero);
            for k in 0..n {
                let mut e = vec![0.0; n];
                e[k] = 1.0;
                let dv = robot.potential_energy(&dual_q(&q, &e)).eps;
                assert!(
                    (dv - g[k]).abs() < 1e-9 * g[k].abs().max(1.0),
                    "{name}: ∂V/∂q_{k}"
                );
            }
        }
    }
}

/// Free motion (zero effort, no friction) integrated with RK4 keeps the
/// total energy `½ q̇ᵀ M q̇ + V`.
#[test]
fn free_motion_conserves_energy() {
    for (name, robot) in robots() {
        let n = robot.dof();
        let (mut q, mut qd) = samples(&robot)[1].clone();
        let accel = |q: &[f64], qd: &[f64]| -> Vec<f64> {
            let m = DMatrix::from_row_slice(n, n, &robot.mass_matrix(q));
            let b = DVector::from_vec(gf(&robot, q, qd, &vec![0.0; n]));
            (-m.cholesky().unwrap().solve(&b)).as_slice().to_vec()
        };
        let energy = |q: &[f64], qd: &[f64]| -> f64 {
            let m = DMatrix::from_row_slice(n, n, &robot.mass_matrix(q));
            let v = DVector::from_column_slice(qd);
            0.5 * (v.transpose() * &m * &v)[0] + robot.potential_energy(q)
        };
        let e0 = energy(&q, &qd);
        let h = 2e-4;
        let axpy = |a: &[f64], s: f64, b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + s * y).collect()
        };
        for _ in 0..2500 {
            let k1q = qd.clone();
            let k1v = accel(&q, &qd);
            let k2q = axpy(&qd, h / 2.0, &k1v);
            let k2v = accel(&axpy(&q, h / 2.0, &k1q), &k2q);
            let k3q = axpy(&qd, h / 2.0, &k2v);
            let k3v = accel(&axpy(&q, h / 2.0, &k2q), &k3q);
            let k4q = axpy(&qd, h, &k3v);
            let k4v = accel(&axpy(&q, h, &k3q), &k4q);
            for i in 0..n {
                q[i] += h / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
                qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
            }
        }
        let e1 = energy(&q, &qd);
        let scale = e0.abs().max(1.0);
        assert!(
            (e1 - e0).abs() < 1e-8 * scale,
            "{name}: energy {e0} -> {e1}"
        );
        // The motion was not trivial.
        assert!(qd.iter().any(|v| v.abs() > 1e-2), "{name}: no motion");
    }
}

/// `τ · ẏ = F · ṗ`: the sliders deliver the power the platform receives.
#[test]
fn parallel_manipulator_power_balance() {
    let robot = Robot::Parallel(pkm(9.81));
    for (q, qd) in samples(&robot) {
        let qdd = [0.7, -0.4];
        let mut tau = [0.0; 2];
        robot.inverse_dynamics(&q, &qd, &qdd, &mut tau);
        let f = gf(&robot, &q, &qd, &qdd);
        let mut yd = [0.0; 2];
        robot.actuator_rates(&q, &qd, &mut yd);
        let p_act = tau[0] * yd[0] + tau[1] * yd[1];
        let p_plat = f[0] * qd[0] + f[1] * qd[1];
        assert!((p_act - p_plat).abs() < 1e-9 * p_plat.abs().max(1.0));
    }
}

#[test]
fn motor_torque_follows_the_transmission() {
    let mut a = arm5();
    a.gear_ratio = vec![7.0, 5.0, 3.0, 2.0, 1.5];
    a.rotor_inertia = vec![1e-3, 2e-3, 3e-3, 4e-3, 5e-3];
    a.rotor_damping = vec![0.01, 0.02, 0.03, 0.04, 0.05];
    let (q, qd) = (
        vec![0.1, 0.2, -0.3, 0.4, 0.5],
        vec![0.5, -0.4, 0.3, -0.2, 0.1],
    );
    let qdd = vec![1.0, -1.0, 0.5, 2.0, -0.5];
    let mut joint = vec![0.0; 5];
    let mut motor = vec![0.0; 5];
    a.joint_torque(&q, &qd, &qdd, true, &mut joint);
    a.motor_torque(&q, &qd, &qdd, &mut motor);
    for i in 0..5 {
        let n = a.gear_ratio[i];
        let want = joint[i] / n + n * a.rotor_inertia[i] * qdd[i] + n * a.rotor_damping[i] * qd[i];
        assert!((motor[i] - want).abs() < 1e-12);
    }
}

/// `det(J Jᵀ)` against the Jacobian of `p(q)` taken by dual numbers.
#[test]
fn manipulability_matches_end_effector_jacobian() {
    for (name, robot) in robots() {
        let n = robot.dof();
        for (q, _) in samples(&robot) {
            let cols: Vec<[f64; 2]> = (0..n)
                .map(|k| {
                    let mut e = vec![0.0; n];
                    e[k] = 1.0;
                    let p = robot.end_effector(&dual_q(&q, &e));
                    [p[0].eps, p[1].eps]
                })
                .collect();
            let det = match &robot {
                Robot::Serial(_) => {
                    let sxx: f64 = cols.iter().map(|c| c[0] * c[0]).sum();
                    let syy: f64 = cols.iter().map(|c| c[1] * c[1]).sum();
                    let sxy: f64 = cols.iter().map(|c| c[0] * c[1]).sum();
                    sxx * syy - sxy * sxy
                }
                // For the manipulator p = q; its J is the slider Jacobian.
                Robot::Parallel(p) => p.jacobian_determinant(&q).powi(2),
            };
            let got = robot.manipulability_squared(&q);
            assert!(
                (got - det).abs() < 1e-10 * det.abs().max(1.0),
                "{name}: {got} vs {det}"
            );
        }
    }
}
