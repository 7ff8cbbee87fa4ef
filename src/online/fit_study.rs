//! The fit study of `nefumop evaluate`: the model's data trained again with
//! other inputs, clustering radii and rule caps, and the model's error per
//! output beside the roughness of the data itself, below which a smooth
//! function of the inputs does not generalize.

use std::fmt::Write;

use serde::{Deserialize, Serialize};

use super::evaluate::Evaluation;
use super::features::Inputs;
use super::train::{split, train, Dataset, Model};

/// One variant: the model's data trained with these inputs, radius and
/// rule cap (everything else the model's).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitRow {
    /// Absent in evaluations saved before the inputs were a setting.
    #[serde(default = "Inputs::legacy")]
    pub inputs: Inputs,
    pub radius: f64,
    pub max_rules: usize,
    pub rules: usize,
    pub clusters_found: usize,
    pub train_rms: f64,
    pub test_rms: f64,
}

/// The model's RMS error on one output, and the output's roughness
/// ([`roughness`]), all in the training rows' unit coordinates.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OutputFit {
    pub name: String,
    pub train_rms: f64,
    pub test_rms: f64,
    pub roughness: f64,
    /// The same output's training and test RMS fitted by a network of its
    /// own (the model's settings), as the thesis's NeFIK and NeFOTC are
    /// separate networks; absent in evaluations saved before it.
    #[serde(default)]
    pub separate: Option<[f64; 2]>,
}

/// The radii and rule caps of the study, with the model's inputs.
const RADII: [f64; 3] = [0.3, 0.5, 0.9];
const RULES: [usize; 3] = [10, 30, 60];

/// The study: the model's inputs with every radius × rule cap, then every
/// other input set with the model's radius and cap.
pub fn study(model: &Model, data: &Dataset) -> Result<Vec<FitRow>, String> {
    let own = model.settings.inputs;
    let mut variants: Vec<(Inputs, f64, usize)> = Vec::new();
    for radius in RADII {
        variants.extend(RULES.iter().map(|&r| (own, radius, r)));
    }
    variants.extend(Inputs::ALL.into_iter().filter(|&i| i != own).map(|i| {
        (
            i,
            model.settings.clustering.radius,
            model.settings.max_rules,
        )
    }));
    let mut rows: Vec<FitRow> = Vec::new();
    for (inputs, radius, max_rules) in variants {
        let mut settings = model.settings.clone();
        settings.inputs = inputs;
        settings.clustering.radius = radius;
        settings.max_rules = max_rules;
        let m = train(data, &settings)?;
        let last = m.history.last().ok_or("a training with no epoch")?;
        // A cap above the rules clustering found repeats the row before.
        if rows.last().is_some_and(|r| {
            r.inputs == inputs && r.radius == radius && r.rules == m.network.rules.len()
        }) {
            continue;
        }
        rows.push(FitRow {
            inputs,
            radius,
            max_rules,
            rules: m.network.rules.len(),
            clusters_found: m.clusters_found,
            train_rms: last.train_rms,
            test_rms: last.test_rms,
        });
    }
    Ok(rows)
}

/// The roughness of each output along the tasks' samples: the
/// second-difference estimate `σ̂² = ⅔ · mean over interior samples of
/// (y_k − (y_{k−1} + y_{k+1})/2)²`, in the unit coordinates `unit` gives.
/// For outputs that vary smoothly from sample to sample it is small; for
/// independent noise of deviation σ it is σ. A smooth function of inputs
/// that change little between neighbouring samples follows an output this
/// rough on its training rows only by bending to them; on unseen tasks its
/// RMS error is about this or more.
pub fn roughness(data: &Dataset, unit: &dyn Fn(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let m = data.n_actuators + 1;
    let (mut sum, mut count) = (vec![0.0; m], 0usize);
    for i in 1..data.task.len().saturating_sub(1) {
        let same = data.task[i - 1] == data.task[i] && data.task[i + 1] == data.task[i];
        if !same {
            continue;
        }
        let (a, b, c) = (
            unit(&data.outputs[i - 1]),
            unit(&data.outputs[i]),
            unit(&data.outputs[i + 1]),
        );
        for j in 0..m {
            let d = b[j] - 0.5 * (a[j] + c[j]);
            sum[j] += d * d;
        }
        count += 1;
    }
    sum.iter()
        .map(|s| (s / (1.5 * count.max(1) as f64)).sqrt())
        .collect()
}

/// The training and test RMS of output `j` fitted by a network of its own,
/// with `model`'s settings.
fn separate(model: &Model, data: &Dataset, j: usize) -> Result<[f64; 2], String> {
    let one = Dataset {
        n_actuators: 0,
        outputs: data.outputs.iter().map(|y| vec![y[j]]).collect(),
        ..data.clone()
    };
    let m = train(&one, &model.settings)?;
    let last = m.history.last().ok_or("a training with no epoch")?;
    Ok([last.train_rms, last.test_rms])
}

/// The model's error per output on its training and test rows, the
/// roughness of each output over the whole dataset, and each output
/// fitted by a network of its own.
pub fn outputs(model: &Model, data: &Dataset) -> Result<Vec<OutputFit>, String> {
    let (s, _, _) = split(data, model.settings.inputs);
    let m = data.n_actuators + 1;
    let per_output = |xs: &[Vec<f64>], ys: &[Vec<f64>]| {
        let mut sum = vec![0.0; m];
        let mut o = vec![0.0; m];
        for (x, y) in xs.iter().zip(ys) {
            model.network.eval(x, &mut o);
            for j in 0..m {
                sum[j] += (o[j] - y[j]).powi(2);
            }
        }
        sum.iter()
            .map(|v| (v / xs.len().max(1) as f64).sqrt())
            .collect::<Vec<_>>()
    };
    let (train, test) = (
        per_output(&s.train_x, &s.train_y),
        per_output(&s.test_x, &s.test_y),
    );
    let rough = roughness(data, &|y| model.outputs.to_unit(y));
    (0..m)
        .map(|j| {
            Ok(OutputFit {
                name: if j < data.n_actuators {
                    format!("τ{}", j + 1)
                } else {
                    "h".into()
                },
                train_rms: train[j],
                test_rms: test[j],
                roughness: rough[j],
                separate: Some(separate(model, data, j)?),
            })
        })
        .collect()
}

/// The study's section of the report, against the targets: training RMS ≤
/// 1e-2, test RMS ≤ 2× the training RMS.
pub fn section(o: &mut String, e: &Evaluation, model: &Model) {
    if e.fit_study.is_empty() {
        return;
    }
    let own = model.settings.inputs;
    let _ = writeln!(o, "## The fit: inputs, rules and radius\n");
    let _ = writeln!(o, "The same data trained with each input set, clustering radius `r_a` and rule cap, everything else as the model's (targets: training RMS ≤ 1e-2, test RMS ≤ 2 × training RMS). The model's inputs are `{}` {}.\n", own.label(), own.describe());
    let _ = writeln!(
        o,
        "| inputs | r_a | rules kept (found) | train RMS | test RMS | test / train |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|");
    for r in &e.fit_study {
        let _ = writeln!(
            o,
            "| `{}` | {} | {} ({}) | {:.3e} | {:.3e} | {:.2} |",
            r.inputs.label(),
            r.radius,
            r.rules,
            r.clusters_found,
            r.train_rms,
            r.test_rms,
            r.test_rms / r.train_rms
        );
    }
    let best_train = e
        .fit_study
        .iter()
        .min_by(|a, b| a.train_rms.total_cmp(&b.train_rms));
    let best_test = e
        .fit_study
        .iter()
        .min_by(|a, b| a.test_rms.total_cmp(&b.test_rms));
    if let (Some(a), Some(b)) = (best_train, best_test) {
        let _ = write!(
            o,
            "\nThe lowest training error, {:.3e} (`{}`, r_a = {}, {} rules), is {:.1} times the target of 1e-2, and its test error {:.2} times its training error; the lowest test error, {:.3e}, comes with `{}` and {} rules.",
            a.train_rms,
            a.inputs.label(),
            a.radius,
            a.rules,
            a.train_rms / 1e-2,
            a.test_rms / a.train_rms,
            b.test_rms,
            b.inputs.label(),
            b.rules,
        );
    }
    // Said only where the runs show it: with the model's inputs, the most
    // rules against the fewest.
    let mine = || e.fit_study.iter().filter(|r| r.inputs == own);
    let most = mine().max_by_key(|r| r.rules);
    let fewest = mine().min_by_key(|r| r.rules);
    if let (Some(m), Some(f)) = (most, fewest) {
        if m.train_rms < f.train_rms && m.test_rms > f.test_rms {
            let _ = write!(
                o,
                " With {} rules instead of {}, the training error falls from {:.3e} to {:.3e} and the test error rises from {:.3e} to {:.3e}: the network overfits the {} training rows before it fits them.",
                m.rules, f.rules, f.train_rms, m.train_rms, f.test_rms, m.test_rms, e.train_rows
            );
        }
    }
    let _ = writeln!(o, "\n");
    outputs_section(o, e);
    let _ = writeln!(
        o,
        "docs/online-fit.md keeps the measurements this report does not make (more tasks, a uniform grid).\n"
    );
}

/// The model's error per output beside the data's roughness.
fn outputs_section(o: &mut String, e: &Evaluation) {
    if e.outputs.is_empty() {
        return;
    }
    let _ = writeln!(o, "The model's error on each output, beside the roughness of that output along the tasks' own samples (the second-difference estimate: ⅔ of the mean square of `y_k − (y_{{k−1}} + y_{{k+1}})/2`, square-rooted; about σ for noise of deviation σ, small for an output that varies smoothly from sample to sample). An output this rough changes between neighbouring samples, whose inputs differ little, by about its roughness: a smooth function of the inputs follows that on the training rows only by bending to them, and on tasks it has not seen its error stays at about the roughness or above.\n");
    let _ = writeln!(o, "The last two columns fit each output by a network of its own (the model's inputs, radius and rule cap), as the thesis's NeFIK and NeFOTC are separate networks.\n");
    let _ = writeln!(
        o,
        "| output | train RMS | test RMS | roughness of the data | own network: train RMS | test RMS |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|");
    let cell = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.3e}"));
    for f in &e.outputs {
        let _ = writeln!(
            o,
            "| {} | {:.3e} | {:.3e} | {:.3e} | {} | {} |",
            f.name,
            f.train_rms,
            f.test_rms,
            f.roughness,
            cell(f.separate.map(|s| s[0])),
            cell(f.separate.map(|s| s[1]))
        );
    }
    let combined = |i: usize| -> Option<f64> {
        let sq: Option<f64> = e.outputs.iter().map(|f| Some(f.separate?[i].powi(2))).sum();
        Some((sq? / e.outputs.len() as f64).sqrt())
    };
    if let (Some(a), Some(b)) = (combined(0), combined(1)) {
        let _ = writeln!(
            o,
            "\nSeparate networks, {} rules at most each, together: training RMS {a:.3e}, test RMS {b:.3e} (one network for all outputs: {:.3e}, {:.3e}).",
            e.rules_cap, e.train_rms, e.test_rms
        );
    }
    let m = e.outputs.len() as f64;
    let floor = (e.outputs.iter().map(|f| f.roughness.powi(2)).sum::<f64>() / m).sqrt();
    let roughest = e
        .outputs
        .iter()
        .max_by(|a, b| a.roughness.total_cmp(&b.roughness));
    if let Some(r) = roughest {
        let _ = writeln!(
            o,
            "\nOver all outputs the roughness alone is an RMS of {floor:.3e}, {:.1} times the target of 1e-2; the roughest output is {} ({:.3e}).\n",
            floor / 1e-2,
            r.name,
            r.roughness
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dataset of one output column `h` along `tasks` tasks of `n`
    /// samples, from `f(task, k)`.
    fn data(tasks: usize, n: usize, f: impl Fn(usize, usize) -> f64) -> Dataset {
        let rows = tasks * n;
        Dataset {
            n_actuators: 0,
            task: (0..rows).map(|i| i / n).collect(),
            sample: (0..rows).map(|i| i % n).collect(),
            steps: vec![n; rows],
            inputs: vec![vec![0.0; 6]; rows],
            outputs: (0..rows).map(|i| vec![f(i / n, i % n)]).collect(),
        }
    }

    /// Smooth outputs are not rough; independent noise of deviation σ is
    /// σ rough; and a task's last sample is not compared with the next
    /// task's first.
    #[test]
    fn roughness_is_small_for_smooth_outputs_and_sigma_for_noise() {
        let id = |y: &[f64]| y.to_vec();
        let smooth = data(5, 200, |t, k| t as f64 + (k as f64 / 40.0).sin());
        assert!(roughness(&smooth, &id)[0] < 1e-3);
        let mut rng = crate::online::rng::SplitMix64::new(7);
        let noise: Vec<f64> = (0..20_000).map(|_| rng.range(-1.0, 1.0)).collect();
        let noisy = data(10, 2000, |t, k| noise[t * 2000 + k]);
        let sigma = (1.0f64 / 3.0).sqrt(); // U(−1, 1)
        let r = roughness(&noisy, &id)[0];
        assert!((r / sigma - 1.0).abs() < 0.05, "{r} against {sigma}");
        let jumps = data(50, 10, |t, _| 100.0 * t as f64);
        assert_eq!(roughness(&jumps, &id)[0], 0.0);
    }
}
