//! Training the online planner: read a dataset, split it 90/10 by task,
//! cluster, initialize the network and train it by the hybrid rule
//! (docs/formulation.md §5), recording the RMS errors per epoch.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::clustering::{subtractive, ClusteringSettings};
use super::features::{Inputs, Sample};
use super::rng::SplitMix64;
use super::tsukamoto::{Network, Scaling};

/// A dataset's columns between the sample and the outputs: `p, ṗ, p_T`.
pub const N_COLUMNS: usize = 6;

/// A dataset read back: per row, task id, sample index, the columns
/// `(p, ṗ, p_T)` and the outputs `(τ, h)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    pub n_actuators: usize,
    pub task: Vec<usize>,
    /// The row's sample index `k`, and its task's number of samples `N`.
    pub sample: Vec<usize>,
    pub steps: Vec<usize>,
    pub inputs: Vec<Vec<f64>>,
    pub outputs: Vec<Vec<f64>>,
}

impl Dataset {
    /// Reads a file written by `trajbench dataset`; errors name the line.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = crate::fsio::read_capped(path, crate::fsio::MAX_DATA_FILE)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text.lines();
        let head = lines
            .next()
            .ok_or(format!("{}: empty file", path.display()))?;
        let cols: Vec<&str> = head.split(',').collect();
        let n_actuators = cols.iter().filter(|c| c.starts_with("tau")).count();
        if n_actuators == 0
            || cols.len() != 2 + N_COLUMNS + n_actuators + 1
            || cols.last() != Some(&"h")
        {
            return Err(format!(
                "{}:1: not a trajbench dataset header: {head}",
                path.display()
            ));
        }
        let mut d = Dataset {
            n_actuators,
            task: Vec::new(),
            sample: Vec::new(),
            steps: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
        };
        let mut seen = std::collections::HashSet::new();
        for (i, l) in lines.enumerate() {
            let v: Result<Vec<f64>, _> = l.split(',').map(str::parse::<f64>).collect();
            let v = v.map_err(|e| format!("{}:{}: {e}", path.display(), i + 2))?;
            if v.len() != cols.len() || v.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "{}:{}: expected {} finite numbers",
                    path.display(),
                    i + 2,
                    cols.len()
                ));
            }
            let (task, sample) = (index(v[0]), index(v[1]));
            let (Some(task), Some(sample)) = (task, sample) else {
                return Err(format!(
                    "{}:{}: the task and the sample must be non-negative integers",
                    path.display(),
                    i + 2
                ));
            };
            // A task's samples are 0, 1, 2, … on consecutive rows.
            let expected = match d.task.last() {
                Some(&t) if t == task => d.sample.last().map_or(0, |s| s + 1),
                _ => 0,
            };
            let new_task = expected == 0;
            if sample != expected || (new_task && !seen.insert(task)) {
                return Err(format!(
                    "{}:{}: task {task} sample {sample}: a task's samples must be 0, 1, 2, … on \
                     consecutive rows (rows sorted by task then sample, as `trajbench dataset` writes)",
                    path.display(),
                    i + 2
                ));
            }
            d.task.push(task);
            d.sample.push(sample);
            d.inputs.push(v[2..2 + N_COLUMNS].to_vec());
            d.outputs.push(v[2 + N_COLUMNS..].to_vec());
        }
        if d.task.is_empty() {
            return Err(format!("{}: no rows", path.display()));
        }
        d.steps = steps_of(&d.task, &d.sample);
        Ok(d)
    }

    /// The network's inputs `set` at row `i`.
    pub fn features(&self, set: Inputs, i: usize) -> Vec<f64> {
        let c = &self.inputs[i];
        set.of(&Sample {
            p: [c[0], c[1]],
            pd: [c[2], c[3]],
            target: [c[4], c[5]],
            k: self.sample[i],
            steps: self.steps[i],
        })
    }

    /// The first `n` rows (the tasks' numbers of samples as read).
    pub fn truncate(&mut self, n: usize) {
        self.task.truncate(n);
        self.sample.truncate(n);
        self.steps.truncate(n);
        self.inputs.truncate(n);
        self.outputs.truncate(n);
    }

    /// Whether task `id` is held out for testing: every tenth task.
    pub fn is_test_task(id: usize) -> bool {
        id % 10 == 9
    }
}

/// A dataset's task or sample column as an index: a non-negative integer
/// that a `usize` holds.
fn index(x: f64) -> Option<usize> {
    (x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(53)).then_some(x as usize)
}

/// Per row, the number of samples of its task (rows grouped by task).
fn steps_of(task: &[usize], sample: &[usize]) -> Vec<usize> {
    let mut steps = vec![0; task.len()];
    let mut start = 0;
    for i in 0..=task.len() {
        if i == task.len() || task[i] != task[start] {
            let n = sample[i - 1] + 1;
            steps[start..i].iter_mut().for_each(|s| *s = n);
            start = i;
        }
    }
    steps
}

/// Settings of training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSettings {
    /// What the network sees at a sample ([`Inputs`]); a model file that
    /// names none was trained on [`Inputs::Target`].
    #[serde(default = "Inputs::legacy")]
    pub inputs: Inputs,
    pub clustering: ClusteringSettings,
    /// Hybrid epochs (one LM step on the premises, then least squares).
    pub epochs: usize,
    /// Ridge of the consequents' least squares.
    pub ridge: f64,
    /// At most this many rules (the centres of highest potential).
    pub max_rules: usize,
    /// Subtractive clustering runs on at most this many training rows, an
    /// evenly spaced sample ([`evenly_spaced`]): its cost grows as the
    /// square of the rows it sees.
    #[serde(default = "default_cluster_rows")]
    pub cluster_rows: usize,
    /// The epochs train on at most this many training rows, an evenly
    /// spaced sample, and the consequents are fitted once more on every
    /// training row at the end: a Levenberg–Marquardt step forms the
    /// Jacobian of every residual (rows × outputs × 12 per rule), 2.3 GB at
    /// 200 000 rows of the arm.
    #[serde(default = "default_epoch_rows")]
    pub epoch_rows: usize,
}

fn default_cluster_rows() -> usize {
    4000
}

fn default_epoch_rows() -> usize {
    20_000
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            inputs: Inputs::Remaining,
            clustering: ClusteringSettings::default(),
            epochs: 20,
            ridge: 1e-8,
            max_rules: 30,
            cluster_rows: default_cluster_rows(),
            epoch_rows: default_epoch_rows(),
        }
    }
}

/// `k` indices evenly spaced over `0..n` (`⌊i n / k⌋`, every row when
/// `n ≤ k`): the rows are ordered by task, so the sample spans every task.
pub fn evenly_spaced(n: usize, k: usize) -> Vec<usize> {
    if n <= k {
        return (0..n).collect();
    }
    (0..k).map(|i| i * n / k).collect()
}

/// One epoch's errors (unit-hypercube outputs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Epoch {
    pub epoch: usize,
    pub train_rms: f64,
    pub test_rms: f64,
}

/// A trained planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    pub network: Network,
    pub inputs: Scaling,
    pub outputs: Scaling,
    pub n_actuators: usize,
    pub settings: TrainSettings,
    pub train_rows: usize,
    pub test_rows: usize,
    /// Rules that clustering found before `max_rules` was applied.
    pub clusters_found: usize,
    pub history: Vec<Epoch>,
    pub training_seconds: f64,
}

impl Model {
    /// Reads a model file (`nefumop train`'s JSON) and checks it
    /// ([`Model::validate`]); the message names the file.
    pub fn read(path: &Path) -> Result<Model, String> {
        let text = crate::fsio::read_capped(path, crate::fsio::MAX_TEXT_FILE)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let model: Model = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a model: {e}", path.display()))?;
        model
            .validate()
            .map_err(|e| format!("{}: not a usable model: {e}", path.display()))?;
        Ok(model)
    }

    /// Checks a model read from a file as strictly as a problem file: at
    /// least one rule; every array of the size the network says (inputs,
    /// outputs = actuators + 1); every number finite, widths and the
    /// scalings' ranges usable. The message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let net = &self.network;
        let inputs = self.settings.inputs;
        if net.n_inputs != inputs.count() {
            return Err(format!(
                "network.n_inputs is {}, settings.inputs = \"{}\" has {}",
                net.n_inputs,
                inputs.label(),
                inputs.count()
            ));
        }
        if net.n_outputs != self.n_actuators + 1 {
            return Err(format!(
                "network.n_outputs is {}, n_actuators + 1 = {}",
                net.n_outputs,
                self.n_actuators + 1
            ));
        }
        if net.rules.is_empty() {
            return Err("network.rules is empty: a model needs at least one rule".into());
        }
        for (j, r) in net.rules.iter().enumerate() {
            for (field, v, n) in [
                ("centre", &r.centre, net.n_inputs),
                ("width", &r.width, net.n_inputs),
                ("sigma", &r.sigma, net.n_outputs),
                ("kappa", &r.kappa, net.n_outputs),
            ] {
                if v.len() != n {
                    return Err(format!(
                        "network.rules[{j}].{field} has {} entries, expected {n}",
                        v.len()
                    ));
                }
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Err(format!(
                        "network.rules[{j}].{field}[{i}] is not a finite number"
                    ));
                }
            }
            if let Some(i) = r.width.iter().position(|&b| !(b > 0.0)) {
                return Err(format!("network.rules[{j}].width[{i}] must be > 0"));
            }
        }
        for (field, s, n) in [
            ("inputs", &self.inputs, net.n_inputs),
            ("outputs", &self.outputs, net.n_outputs),
        ] {
            if s.min.len() != n || s.max.len() != n {
                return Err(format!("{field}: min and max need {n} entries each"));
            }
            if s.min.iter().chain(&s.max).any(|x| !x.is_finite()) {
                return Err(format!("{field}: min and max must be finite"));
            }
        }
        Ok(())
    }

    /// The outputs `(τ, h)` at the physical inputs `x`.
    pub fn query(&self, x: &[f64], out: &mut [f64]) {
        let z = self.inputs.to_unit(x);
        let mut o = vec![0.0; out.len()];
        self.network.eval(&z, &mut o);
        out.copy_from_slice(&self.outputs.from_unit(&o));
    }
}

/// RMS error of the network over rows already in unit coordinates.
pub fn rms(net: &Network, xs: &[Vec<f64>], ys: &[Vec<f64>]) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let l = net.loss(xs, ys);
    (2.0 * l / (xs.len() * net.n_outputs) as f64).sqrt()
}

/// The inputs (unit coordinates) moved by `U(−fraction, fraction)` each.
pub fn perturbed(xs: &[Vec<f64>], fraction: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut r = SplitMix64::new(seed);
    xs.iter()
        .map(|x| x.iter().map(|v| v + r.range(-fraction, fraction)).collect())
        .collect()
}

/// The rows of `d` split into training and test sets, in unit coordinates.
pub struct Split {
    pub train_x: Vec<Vec<f64>>,
    pub train_y: Vec<Vec<f64>>,
    pub test_x: Vec<Vec<f64>>,
    pub test_y: Vec<Vec<f64>>,
}

/// Splits and scales with the training rows' ranges; the inputs are the
/// set `inputs`.
pub fn split(d: &Dataset, inputs: Inputs) -> (Split, Scaling, Scaling) {
    let train: Vec<usize> = (0..d.task.len())
        .filter(|&i| !Dataset::is_test_task(d.task[i]))
        .collect();
    let test: Vec<usize> = (0..d.task.len())
        .filter(|&i| Dataset::is_test_task(d.task[i]))
        .collect();
    let pick =
        |idx: &[usize], v: &[Vec<f64>]| idx.iter().map(|&i| v[i].clone()).collect::<Vec<_>>();
    let features = |idx: &[usize]| {
        idx.iter()
            .map(|&i| d.features(inputs, i))
            .collect::<Vec<_>>()
    };
    let (tx, ty) = (features(&train), pick(&train, &d.outputs));
    let si = Scaling::fit(&tx);
    let so = Scaling::fit(&ty);
    let unit = |s: &Scaling, v: Vec<Vec<f64>>| v.iter().map(|r| s.to_unit(r)).collect::<Vec<_>>();
    let split = Split {
        train_x: unit(&si, tx),
        train_y: unit(&so, ty),
        test_x: unit(&si, features(&test)),
        test_y: unit(&so, pick(&test, &d.outputs)),
    };
    (split, si, so)
}

/// Trains a model on `d`.
pub fn train(d: &Dataset, settings: &TrainSettings) -> Result<Model, String> {
    settings.clustering.validate()?;
    let t0 = std::time::Instant::now();
    let (s, si, so) = split(d, settings.inputs);
    if s.train_x.is_empty() {
        return Err("no training rows (every task is a test task)".into());
    }
    if s.test_x.is_empty() {
        return Err(
            "no test rows: one task in ten (ids 9, 19, 29, …) is held out for testing, and none of \
             this dataset's solved tasks is one; generate at least 10 tasks"
                .into(),
        );
    }
    if settings.cluster_rows == 0 || settings.epoch_rows == 0 {
        return Err("cluster_rows and epoch_rows must be at least 1".into());
    }
    // Clustering on joint input–output rows (docs/formulation.md §5), of a
    // sample when there are many.
    let sample = evenly_spaced(s.train_x.len(), settings.cluster_rows);
    let joint: Vec<Vec<f64>> = sample
        .iter()
        .map(|&i| s.train_x[i].iter().chain(&s.train_y[i]).copied().collect())
        .collect();
    let centres = subtractive(&joint, &settings.clustering)?;
    let found = centres.len();
    let a: Vec<Vec<f64>> = centres
        .iter()
        .take(settings.max_rules)
        .map(|&i| s.train_x[sample[i]].clone())
        .collect();
    // The rows the epochs train on.
    let rows = evenly_spaced(s.train_x.len(), settings.epoch_rows);
    let sampled = rows.len() < s.train_x.len();
    let (ex, ey): (Vec<Vec<f64>>, Vec<Vec<f64>>) = if sampled {
        rows.iter()
            .map(|&i| (s.train_x[i].clone(), s.train_y[i].clone()))
            .unzip()
    } else {
        (Vec::new(), Vec::new())
    };
    let (ex, ey) = if sampled {
        (&ex[..], &ey[..])
    } else {
        (&s.train_x[..], &s.train_y[..])
    };
    // b = r_a (max − min)/√8 per input; the unit box has max − min = 1.
    let width = settings.clustering.radius / 8f64.sqrt();
    let n_out = d.n_actuators + 1;
    let mut net = Network::new(a, vec![width; settings.inputs.count()], n_out);
    net.fit_consequents(ex, ey, settings.ridge)?;
    let mut history = vec![Epoch {
        epoch: 0,
        train_rms: rms(&net, &s.train_x, &s.train_y),
        test_rms: rms(&net, &s.test_x, &s.test_y),
    }];
    let mut mu = 1e-2;
    for epoch in 1..=settings.epochs {
        mu = net.premise_step(ex, ey, mu).0;
        let last = epoch == settings.epochs;
        // The last fit of the consequents sees every training row.
        if sampled && last {
            net.fit_consequents(&s.train_x, &s.train_y, settings.ridge)?;
        } else {
            net.fit_consequents(ex, ey, settings.ridge)?;
        }
        history.push(Epoch {
            epoch,
            train_rms: rms(&net, &s.train_x, &s.train_y),
            test_rms: rms(&net, &s.test_x, &s.test_y),
        });
    }
    Ok(Model {
        network: net,
        inputs: si,
        outputs: so,
        n_actuators: d.n_actuators,
        settings: settings.clone(),
        train_rows: s.train_x.len(),
        test_rows: s.test_x.len(),
        clusters_found: found,
        history,
        training_seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_evenly_spaced_sample_spans_the_rows() {
        assert_eq!(evenly_spaced(5, 10), vec![0, 1, 2, 3, 4]);
        assert_eq!(evenly_spaced(10, 4), vec![0, 2, 5, 7]);
        let s = evenly_spaced(200_000, 4000);
        assert_eq!(s.len(), 4000);
        assert!(s.windows(2).all(|w| w[1] > w[0]));
        assert!(*s.last().unwrap() >= 199_950);
    }
}
