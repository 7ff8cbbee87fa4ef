//! IPOPT's `ApplicationReturnStatus` and what it means for the suite.

use crate::result::Status;

/// What one of IPOPT's return codes means here: the suite's status, or an
/// error that is the caller's (an option IPOPT refused, a problem it
/// cannot take).
pub(super) enum Outcome {
    Status(Status),
    Refused,
}

/// IPOPT's name of a return code.
pub(super) fn name(code: i32) -> &'static str {
    match code {
        0 => "Solve_Succeeded",
        1 => "Solved_To_Acceptable_Level",
        2 => "Infeasible_Problem_Detected",
        3 => "Search_Direction_Becomes_Too_Small",
        4 => "Diverging_Iterates",
        5 => "User_Requested_Stop",
        6 => "Feasible_Point_Found",
        -1 => "Maximum_Iterations_Exceeded",
        -2 => "Restoration_Failed",
        -3 => "Error_In_Step_Computation",
        -4 => "Maximum_CpuTime_Exceeded",
        -5 => "Maximum_WallTime_Exceeded",
        -10 => "Not_Enough_Degrees_Of_Freedom",
        -11 => "Invalid_Problem_Definition",
        -12 => "Invalid_Option",
        -13 => "Invalid_Number_Detected",
        -100 => "Unrecoverable_Exception",
        -101 => "NonIpopt_Exception_Thrown",
        -102 => "Insufficient_Memory",
        -199 => "Internal_Error",
        _ => "an unknown return code",
    }
}

/// The suite's reading of return code `code`; `timed_out` when the
/// backend itself stopped IPOPT at the deadline (IPOPT then says
/// `User_Requested_Stop`).
pub(super) fn outcome(code: i32, timed_out: bool) -> Outcome {
    use Status::*;
    Outcome::Status(match code {
        0 => Converged,
        // Acceptable, or feasible only: the common evaluator decides
        // whether it meets the problem's tolerances.
        1 | 3 | 6 => InsufficientProgress,
        2 => Infeasible,
        5 if timed_out => MaxTime,
        5 => InsufficientProgress,
        -1 => MaxIterations,
        -2 => InsufficientProgress,
        -4 | -5 => MaxTime,
        -13 => EvaluationError,
        // Not_Enough_Degrees_Of_Freedom, Invalid_Problem_Definition,
        // Invalid_Option.
        -12..=-10 => return Outcome::Refused,
        _ => NumericalError,
    })
}
