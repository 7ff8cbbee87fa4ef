//! Per-iteration observers (as argmin's `Observe`): a backend hands each
//! [`IterationRecord`] to an observer, and a backend with inner iterations
//! (the ALD) each [`InnerRecord`] too; printing a progress table is one
//! observer, recording the history another.

use std::io::Write;

use crate::result::IterationRecord;

/// Receives one record per (outer) iteration and, from a backend with
/// inner iterations, one per inner iteration (ignored by default).
pub trait Observer {
    fn observe(&mut self, record: &IterationRecord);
    fn observe_inner(&mut self, _record: &InnerRecord) {}
}

/// One accepted step of an inner solve (the ALD's bound-constrained
/// minimization of the augmented Lagrangian `Φ` for one outer iteration).
/// Where a solve crawls, these show it: steps cut far below 1, a measure
/// that does not fall, a free set that keeps changing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerRecord {
    /// The outer iteration the inner solve belongs to (0-based).
    pub outer: usize,
    /// The inner iteration within that solve (0-based).
    pub iteration: usize,
    /// `Φ` at the accepted point.
    pub merit: f64,
    /// The inner optimality measure (the projected gradient's largest
    /// entry, or the projected variant's tangent measure) at the point the
    /// step started from, and the tolerance `ω` it must reach.
    pub measure: f64,
    pub tolerance: f64,
    /// The accepted step length along the projected path (above 1 where a
    /// step from an indefinite Newton matrix was extended).
    pub step: f64,
    /// Trial points the line search evaluated (1: the first was accepted).
    pub trials: usize,
    /// Variables free of their bounds at the start of the step.
    pub free: usize,
}

/// Records every iteration.
#[derive(Debug, Default, Clone)]
pub struct History {
    pub records: Vec<IterationRecord>,
}

impl Observer for History {
    fn observe(&mut self, record: &IterationRecord) {
        self.records.push(record.clone());
    }
}

/// Ignores every record.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Observer for Silent {
    fn observe(&mut self, _record: &IterationRecord) {}
}

/// Prints a progress table to a configurable target.
pub struct TablePrinter<W: Write> {
    out: W,
    printed_header: bool,
    inner: bool,
    printed_inner_header: bool,
}

impl<W: Write> TablePrinter<W> {
    /// A printer of the outer iterations.
    pub fn new(out: W) -> Self {
        Self {
            out,
            printed_header: false,
            inner: false,
            printed_inner_header: false,
        }
    }

    /// Prints the inner iterations too, each subproblem's before its
    /// outer row.
    pub fn with_inner(mut self) -> Self {
        self.inner = true;
        self
    }
}

impl<W: Write> Observer for TablePrinter<W> {
    fn observe(&mut self, r: &IterationRecord) {
        // Printing is best effort: a closed pipe must not stop a solve.
        if !self.printed_header {
            let _ = writeln!(
                self.out,
                "{:>5} {:>6} {:>14} {:>10} {:>10} {:>10}",
                "iter", "inner", "objective", "inf_pr", "stat", "penalty"
            );
            self.printed_header = true;
        }
        let pen = r.penalty.map_or("-".to_string(), |p| format!("{p:.2e}"));
        let _ = writeln!(
            self.out,
            "{:>5} {:>6} {:>14.7e} {:>10.2e} {:>10.2e} {:>10}",
            r.outer, r.inner, r.objective, r.primal_infeasibility, r.stationarity, pen
        );
    }

    fn observe_inner(&mut self, r: &InnerRecord) {
        if !self.inner {
            return;
        }
        if !self.printed_inner_header {
            let _ = writeln!(
                self.out,
                "{:>5} {:>6} {:>14} {:>10} {:>10} {:>10} {:>6} {:>5}",
                "outer", "inner", "merit", "measure", "omega", "step", "trials", "free"
            );
            self.printed_inner_header = true;
        }
        let _ = writeln!(
            self.out,
            "{:>5} {:>6} {:>14.7e} {:>10.2e} {:>10.2e} {:>10.2e} {:>6} {:>5}",
            r.outer, r.iteration, r.merit, r.measure, r.tolerance, r.step, r.trials, r.free
        );
    }
}

/// Sends each record to two observers.
pub struct Tee<'a, 'b>(pub &'a mut dyn Observer, pub &'b mut dyn Observer);

impl Observer for Tee<'_, '_> {
    fn observe(&mut self, record: &IterationRecord) {
        self.0.observe(record);
        self.1.observe(record);
    }

    fn observe_inner(&mut self, record: &InnerRecord) {
        self.0.observe_inner(record);
        self.1.observe_inner(record);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outer_record() -> IterationRecord {
        IterationRecord {
            outer: 0,
            inner: 1,
            objective: 2.0,
            primal_infeasibility: 1e-3,
            stationarity: 1e-4,
            penalty: Some(30.0),
            multiplier_norm: Some(1.0),
            step: None,
            note: None,
            ..Default::default()
        }
    }

    const INNER: InnerRecord = InnerRecord {
        outer: 0,
        iteration: 0,
        merit: 1.5,
        measure: 0.25,
        tolerance: 1e-3,
        step: 0.5,
        trials: 2,
        free: 7,
    };

    /// The table prints the inner iterations only when asked to, under
    /// their own header, each with the values of its record.
    #[test]
    fn the_table_prints_inner_iterations_only_with_inner() {
        for inner in [false, true] {
            let mut out = Vec::new();
            let mut t = TablePrinter::new(&mut out);
            if inner {
                t = t.with_inner();
            }
            t.observe_inner(&INNER);
            t.observe(&outer_record());
            let text = String::from_utf8(out).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            if inner {
                assert_eq!(lines.len(), 4, "{text}");
                assert!(
                    lines[0].contains("merit") && lines[0].contains("trials"),
                    "{text}"
                );
                let fields: Vec<&str> = lines[1].split_whitespace().collect();
                assert_eq!(
                    fields,
                    [
                        "0",
                        "0",
                        "1.5000000e0",
                        "2.50e-1",
                        "1.00e-3",
                        "5.00e-1",
                        "2",
                        "7"
                    ]
                );
            } else {
                assert_eq!(lines.len(), 2, "{text}");
            }
            assert!(lines[lines.len() - 2].contains("penalty"), "{text}");
        }
    }
}
