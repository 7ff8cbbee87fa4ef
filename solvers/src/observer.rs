//! Per-iteration observers (as argmin's `Observe`): a backend hands each
//! [`IterationRecord`] to an observer; printing a progress table is one
//! observer, recording the history another.

use std::io::Write;

use crate::result::IterationRecord;

/// Receives one record per (outer) iteration.
pub trait Observer {
    fn observe(&mut self, record: &IterationRecord);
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
}

impl<W: Write> TablePrinter<W> {
    pub fn new(out: W) -> Self {
        Self {
            out,
            printed_header: false,
        }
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
}

/// Sends each record to two observers.
pub struct Tee<'a, 'b>(pub &'a mut dyn Observer, pub &'b mut dyn Observer);

impl Observer for Tee<'_, '_> {
    fn observe(&mut self, record: &IterationRecord) {
        self.0.observe(record);
        self.1.observe(record);
    }
}
