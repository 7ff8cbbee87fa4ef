//! An argmin observer that follows one penalty subproblem, so that the
//! common history can say what each subproblem's L-BFGS went through.

use std::sync::{Arc, Mutex};

use argmin::core::observers::Observe;
use argmin::core::{Error, IterState, State, KV};

/// What one subproblem's iterations did (the penalty function as argmin
/// sees it, divided by the subproblem's scale).
#[derive(Debug, Clone, Copy, Default)]
struct Trace {
    iterations: usize,
    first_cost: Option<f64>,
    last_cost: f64,
    last_gradient: f64,
}

/// Shared between the executor (which owns the observer) and the loop.
#[derive(Debug, Clone, Default)]
pub struct InnerTrace(Arc<Mutex<Trace>>);

impl InnerTrace {
    fn get(&self) -> Trace {
        *self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn iterations(&self) -> usize {
        self.get().iterations
    }

    /// `P` from its first to its last value and the last `‖∇P‖_∞`, in the
    /// penalty function's own units (`scale` undone).
    pub fn summary(&self, scale: f64) -> String {
        let t = self.get();
        match t.first_cost {
            None => "argmin L-BFGS: no iteration".to_string(),
            Some(first) => format!(
                "argmin L-BFGS: {} iterations, P {:.4e} → {:.4e}, ‖∇P‖∞ {:.1e}",
                t.iterations,
                first * scale,
                t.last_cost * scale,
                t.last_gradient * scale
            ),
        }
    }
}

impl Observe<IterState<Vec<f64>, Vec<f64>, (), (), (), f64>> for InnerTrace {
    fn observe_iter(
        &mut self,
        state: &IterState<Vec<f64>, Vec<f64>, (), (), (), f64>,
        _kv: &KV,
    ) -> Result<(), Error> {
        let mut t = self.0.lock().unwrap_or_else(|e| e.into_inner());
        let cost = state.get_cost();
        t.first_cost.get_or_insert(cost);
        t.last_cost = cost;
        t.last_gradient = state
            .get_gradient()
            .map_or(f64::NAN, |g| g.iter().fold(0.0, |a, v| a.max(v.abs())));
        t.iterations = state.get_iter() as usize;
        Ok(())
    }
}
