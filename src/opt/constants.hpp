#pragma once
// Thresholds of the MPC QP solver (private). Each is a fixed part of the
// method, not a user option; the options in quadgnc/opt/mpc_qp.hpp cover what
// a caller may tune. Grouped by the file that uses them.

namespace quadgnc::opt::detail {

// ---- box rows (box_rows.cpp) ---------------------------------------------------
// A hard box with lb == ub has no interior: its two rows are moved apart by
// this much (relative to the value), far inside the accuracy of hard bounds.
inline constexpr double kFixedBoxPad = 1e-10;
// Both sides of a narrow box start inside it: a slack floor is at most this
// fraction of the box width.
inline constexpr double kNarrowBoxSlackShare = 0.5;

// ---- presolve (presolve.cpp) ----------------------------------------------------
// A state bound side that the reachable box clears by this much (relative to
// the bound) can never bind: its row is left out.
inline constexpr double kRedundantRowMargin = 1e-6;
// Interval propagation proves infeasibility only beyond rounding (relative).
inline constexpr double kPresolveInfeasibleTol = 1e-9;

// ---- starting points (starting_point.cpp) -------------------------------------
// Mehrotra 1992, sec. 7: slacks and multipliers are shifted by 1.5 times the
// most negative component of the projected point.
inline constexpr double kMehrotraShift = 1.5;
// Soft rows: the warm floor of a multiplier relative to its weight (so that
// e = w - l stays representable), and at most this share of the weight.
inline constexpr double kSoftFloorRelative = 1e-12;
inline constexpr double kSoftFloorMaxShare = 0.25;
// Soft rows start cold with l = e = w / 2 (the middle of [0, w]).
inline constexpr double kSoftColdShare = 0.5;

// ---- unconstrained check and active-set phase (active_set.cpp) ------------------
// Solves with the same factorisation when one Newton step from the zero point
// leaves the rounding of the terminal Schur complement above the tolerances.
inline constexpr int kCheckRefinements = 2;
// Rows fixed by the active-set phase sit on a bound: the check accepts them to
// this fraction of tol_primal.
inline constexpr double kActiveRowTolShare = 0.5;
// Multiplier corrections G_AA dl = -t_A after the phase (rounding of its
// rank-one updates), and the slack below which none is needed (x tol_primal).
inline constexpr int kActiveCorrections = 2;
inline constexpr double kActiveCorrectionTol = 1e-3;
// A row is violated beyond this fraction of tol_primal.
inline constexpr double kViolationTolShare = 0.1;
// Goldfarb-Idnani steps per row of the limit: adds and drops together; more
// means cycling by rounding.
inline constexpr int kActiveStepsPerRow = 3;
// The time budget is read every this many steps (a clock read per step costs
// more than the step on short horizons).
inline constexpr int kActiveClockStride = 4;
// The entering row's pivot delta = G_pp - y'y below this fraction of G_pp:
// the row depends on the active ones (no full step).
inline constexpr double kDependentPivot = 1e-11;

// ---- Riccati factorisation and Newton solve (riccati.cpp) ----------------------
// Retry of a failed factorisation: regularisation of Re_k relative to its
// largest diagonal, and of the Schur complement G (first try / retry).
inline constexpr double kBoostedInputReg = 1e-12;
inline constexpr double kSchurReg = 1e-13;
inline constexpr double kBoostedSchurReg = 1e-9;
// A folded tail's pivots must come from its inputs, not from the
// regularisation: pivot^2 at least this multiple of it.
inline constexpr double kFoldPivotOverReg = 1e4;
// Iterative refinement of the terminal multiplier: at most this many forward
// passes, stopped when the error falls below the target (x tol_primal, plus
// rounding of the target itself) or shrinks by less than half.
inline constexpr int kTerminalRefinements = 4;
inline constexpr double kTerminalRefineTarget = 1e-3;
inline constexpr double kTerminalRefineRounding = 1e-14;
inline constexpr double kRefineProgress = 0.5;

// ---- interior-point loop (interior_point.cpp, termination.cpp) -----------------
// Residual history for the stall tests (a power of two above the look-back).
inline constexpr int kResidualHistory = 64;
// "Near": residuals and gap within this factor of their tests, reported as
// kSolvedInaccurate when a limit stops the iteration.
inline constexpr double kNearFactor = 1e3;
// Rounding floor: from this iteration on, with the gap this far below its test,
// a failing residual that has not halved over the last kFloorLookBack
// iterations cannot improve any more.
inline constexpr int kFloorMinIterations = 8;
inline constexpr double kFloorGapShare = 1e-6;
inline constexpr int kFloorLookBack = 5;
inline constexpr double kProgressRatio = 0.5;
// Primal infeasibility by stalling (besides the divergence threshold): from
// this iteration on, a primal residual that has not halved over the look-back,
// multipliers beyond kStallMultiplier x the linear-cost scale and a gap below
// kStallGap relative to the objective.
inline constexpr int kStallMinIterations = 20;
inline constexpr int kStallLookBack = 10;
inline constexpr double kStallMultiplier = 1e4;
inline constexpr double kStallGap = 1e-6;
// Refinement of the corrector stops once the stationarity of the linearised
// system is this fraction of tol_dual (its part of the residual is gone).
inline constexpr double kNewtonRefineTol = 1e-3;
// Safeguard of the Mehrotra corrector: a step must reduce the gap by at least
// this fraction of its length and reach this fraction of the affine step;
// otherwise a pure centring step with sigma at least kSafeguardSigma.
inline constexpr double kSafeguardDecrease = 0.05;
inline constexpr double kSafeguardAffineShare = 0.1;
inline constexpr double kSafeguardSigma = 0.2;
// A step shorter than this has collapsed (numerical failure).
inline constexpr double kCollapsedStep = 1e-12;
// A step that collapses while the primal residual is still above
// kBlockedResidual x tol_primal and has not moved by kBlockedProgress over
// the last kBlockedLookBack iterations: the cone blocks every direction that
// would reduce it (contradictory rows), reported as primal infeasible.
inline constexpr double kBlockedResidual = 1e3;
inline constexpr double kBlockedProgress = 1e-2;
inline constexpr int kBlockedLookBack = 3;
// A warm-started step shorter than this is blocked: the shifted point sits on
// the boundary far from the new solution, and a cold restart is cheaper.
inline constexpr double kBlockedStep = 1e-2;

// ---- crossover (crossover.cpp) -------------------------------------------------
// Tried only after a long step (the active set has settled) ...
inline constexpr double kCrossoverMinStep = 0.9;
// ... with the complementarity within this factor of the gap test (three or
// four iterations before the end; earlier tries misjudge idle rows) ...
inline constexpr double kCrossoverGapWindow = 1e5;
// ... at most this often per solve.
inline constexpr int kCrossoverMaxTries = 2;
// Tapia's indicators: an active row has a multiplier above this multiple of
// its slack, and a slack that the last step at least halved.
inline constexpr double kCrossoverRatio = 10.0;
inline constexpr double kCrossoverSlackShrink = 2.0;
// Augmented Lagrangian: penalty relative to the Hessian scale (one or two
// solves meet tol_primal), at most kCrossoverSolves solves; the first must
// reach kCrossoverFirstTol x tol_primal and each next shrink the violation by
// kCrossoverShrink, else the rows contradict each other; done at
// kCrossoverDoneTol x tol_primal.
inline constexpr double kCrossoverPenalty = 1e8;
inline constexpr int kCrossoverSolves = 4;
inline constexpr double kCrossoverFirstTol = 1e3;
inline constexpr double kCrossoverShrink = 0.1;
inline constexpr double kCrossoverDoneTol = 1e-3;

// ---- warm-start policy (warm_start_policy.cpp) ----------------------------------
// Work of one factorisation in units of one Newton solve (3-4 on the 9-state
// problems); only the comparison of the two paths uses it.
inline constexpr double kFactorizeWork = 3.0;
// The path not taken is tried every kPathProbe-th warm request, every
// kFailedCheckProbe-th after a check that failed (its work is then lost).
inline constexpr int kPathProbe = 16;
inline constexpr int kFailedCheckProbe = 64;
// Cap of the blocked-in-a-row count (2^(30-2) skips: no overflow).
inline constexpr int kMaxBlocks = 30;

}  // namespace quadgnc::opt::detail
