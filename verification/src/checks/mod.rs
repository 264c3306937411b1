//! The conditions of docs/SPEC.md §4, each decided for a gain set with its numbers, one file each, and
//! their registry [`Check`].
//!
//! Pure functions of configurations and run figures, on the model and controller libraries
//! (never the FMUs):
//! - [`hurwitz`]: check 1, every inner-loop channel's `Omega` and the CLIK error dynamics;
//! - [`condition_48`]: check 2, the sufficient condition (48) on the CLIK orientation gains;
//! - [`linearization`]: check 3, the closed loop linearised about hover and points along the
//!   reference (one controller period);
//! - [`lyapunov`]: check 4, `Q`, `P_z` positive definite and the `V_o`, `V_i` series of a run
//!   ([`lyapunov_matrices`], [`lyapunov_series`]);
//! - [`tracking`]: check 5, the error figures of a run (Figs. 4-5) against the scenario's limits.
//!
//! Adding a check: its file here, its line in the `checks!` table below, and its decide call in
//! the crate's `decide_check`.

use serde::Serialize;

mod condition48;
mod format;
mod hurwitz;
mod linearization;
mod lyapunov;
mod tracking;
mod ultimate_bound;

pub use condition48::condition_48;
pub use hurwitz::{ChannelEigen, clik_orientation_matrix, hurwitz, hurwitz_channels};
pub use linearization::{
    EquilibriumDirection, Linearization, LinearizationOptions, Mode, PointsCache, hover_reference,
    linearization, linearization_along, linearization_along_cached, linearization_with, linearize,
    points_along_reference, try_hover_reference,
};
pub use lyapunov::{
    GROWTH_FACTOR, LyapunovMatrices, LyapunovSeries, SignalAnalysis, lyapunov, lyapunov_matrices,
    lyapunov_matrix_figures, lyapunov_series, v_i_level, v_o_level,
};
pub use tracking::{TrackingFigure, limit_figures, tracking, tracking_figures};
pub use ultimate_bound::{
    ChannelDecision, DECISION_NOTE, ESTIMATE_TOLERANCE, InnerDecision, MARGIN, Verdict, Violation,
    inner_decision,
};

/// Declares [`Check`] once: each check's variant, id (scenario files, JSON), report title, and
/// whether it is decided on a simulated run's figures.
macro_rules! checks {
    ($($(#[$doc:meta])* $check:ident($id:literal, $title:literal, run: $run:literal);)*) => {
        /// The checks of docs/SPEC.md §4, in report order.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Check {
            $($(#[$doc])* $check),*
        }

        impl Check {
            /// Every check, in report order.
            pub const ALL: [Check; [$($id),*].len()] = [$(Check::$check),*];

            /// The identifier of scenario files and reports (`hurwitz`, ...).
            pub fn id(self) -> &'static str {
                match self {
                    $(Check::$check => $id),*
                }
            }

            /// The title of reports.
            pub fn title(self) -> &'static str {
                match self {
                    $(Check::$check => $title),*
                }
            }

            /// Whether the check is decided on the figures of a simulated run (so `aerial-arm
            /// check`, which only reads the configuration back, leaves it out).
            pub fn needs_run(self) -> bool {
                match self {
                    $(Check::$check => $run),*
                }
            }
        }
    };
}

checks! {
    /// Check 1 ([`hurwitz`]).
    Hurwitz("hurwitz", "Hurwitz: inner-loop channels and CLIK error dynamics", run: false);
    /// Check 2 ([`condition_48`]).
    Condition48("condition48", "Condition (48) on the CLIK orientation gains", run: false);
    /// Check 3 ([`linearization`]).
    Linearization(
        "linearization", "Linearised closed loop about hover and along the reference (one controller period)", run: false
    );
    /// Check 4 ([`lyapunov`]).
    Lyapunov("lyapunov", "Lyapunov: Q, P_z positive definite; V_o, V_i along the run", run: false);
    /// Check 5 ([`tracking`]).
    Tracking("tracking", "5. Tracking (Figs. 4-5)", run: true);
}

impl Check {
    /// The check with this id.
    pub fn from_id(id: &str) -> Option<Check> {
        Check::ALL.into_iter().find(|c| c.id() == id)
    }

    /// The ids of `checks`, in order.
    pub fn ids(checks: impl IntoIterator<Item = Check>) -> Vec<String> {
        checks.into_iter().map(|c| c.id().to_owned()).collect()
    }
}

/// How a [`Criterion`]'s value compares with its bound (serialised as the symbol: `<`, `<=`,
/// `>`, `>=`, `=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Relation {
    /// `value < bound`.
    #[serde(rename = "<")]
    Lt,
    /// `value <= bound`.
    #[serde(rename = "<=")]
    Le,
    /// `value > bound`.
    #[serde(rename = ">")]
    Gt,
    /// `value >= bound`.
    #[serde(rename = ">=")]
    Ge,
    /// `value == bound` (flags: 1 yes, 0 no).
    #[serde(rename = "=")]
    Eq,
}

impl Relation {
    /// Whether `value` relates to `bound` so (false when either is NaN).
    pub fn holds(self, value: f64, bound: f64) -> bool {
        match self {
            Relation::Lt => value < bound,
            Relation::Le => value <= bound,
            Relation::Gt => value > bound,
            Relation::Ge => value >= bound,
            Relation::Eq => value == bound,
        }
    }

    /// The symbol, and the one printed when the relation fails.
    pub fn symbols(self) -> (&'static str, &'static str) {
        match self {
            Relation::Lt => ("<", ">="),
            Relation::Le => ("<=", ">"),
            Relation::Gt => (">", "<="),
            Relation::Ge => (">=", "<"),
            Relation::Eq => ("=", "!="),
        }
    }
}

/// One comparison a check's verdict rests on, as numbers (the JSON report's `criteria`, the
/// Markdown report's criteria table). A check that was evaluated passes exactly when every one
/// of its criteria holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Criterion {
    /// What is compared (`max Re(lambda), joints`, `spectral radius`, ...).
    pub quantity: String,
    /// The measured value (NaN when it could not be computed: the criterion fails).
    pub value: f64,
    /// How it must relate to `bound`.
    pub relation: Relation,
    /// The bound.
    pub bound: f64,
    /// What the bound is, when it has a name (`e_p_max`, `c_o`, ...).
    pub bound_name: Option<String>,
    /// The unit of `value` and `bound` (empty: dimensionless or a count).
    pub unit: &'static str,
    /// `value relation bound`.
    pub holds: bool,
}

impl Criterion {
    /// `quantity`: `value relation bound` in `unit`, decided.
    pub fn new(
        quantity: impl Into<String>,
        value: f64,
        relation: Relation,
        bound: f64,
        unit: &'static str,
    ) -> Self {
        Criterion {
            quantity: quantity.into(),
            value,
            relation,
            bound,
            bound_name: None,
            unit,
            holds: relation.holds(value, bound),
        }
    }

    /// A yes/no criterion: `value` 1 for yes, 0 for no, required to be 1.
    pub fn flag(quantity: impl Into<String>, yes: bool) -> Self {
        Criterion::new(quantity, if yes { 1.0 } else { 0.0 }, Relation::Eq, 1.0, "")
    }

    /// The same with the bound's name.
    pub fn named(mut self, bound_name: impl Into<String>) -> Self {
        self.bound_name = Some(bound_name.into());
        self
    }

    /// `0.0349 > 0.025 (e_o_max)`, as the reports print it (`yes` or `no` for a
    /// [`Criterion::flag`]).
    pub fn comparison(&self) -> String {
        if self.relation == Relation::Eq && self.bound == 1.0 && self.unit.is_empty() {
            return if self.holds { "yes" } else { "no" }.to_owned();
        }
        let u = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let (ok, bad) = self.relation.symbols();
        let named = self
            .bound_name
            .as_deref()
            .map_or_else(String::new, |n| format!(" ({n})"));
        if self.value.is_nan() {
            return format!(
                "not measured (must be {ok} {}{u}{named})",
                format::g4(self.bound)
            );
        }
        format!(
            "{}{u} {} {}{u}{named}",
            format::g4(self.value),
            if self.holds { ok } else { bad },
            format::g4(self.bound),
        )
    }
}

/// The verdict of one check, with its figures.
#[derive(Debug, Clone)]
pub struct CheckResult {
    /// The check's [`Check::id`].
    pub id: &'static str,
    /// Its [`Check::title`].
    pub title: String,
    /// Whether the condition holds (false when it was not evaluated).
    pub passed: bool,
    /// Why the check could not be decided on this run's data (a run shorter than its
    /// transient, ...), if so; then `passed` is false, and a required check fails the run.
    pub not_evaluated: Option<String>,
    /// Whether the scenario requires it (set when decided for a scenario).
    pub required: bool,
    /// One-sentence verdict with the key figure(s).
    pub summary: String,
    /// Notes for the report (what was linearised, "sufficient, not necessary", ...).
    pub notes: Vec<String>,
    /// The comparisons the verdict rests on: when evaluated, `passed` is every one holding.
    pub criteria: Vec<Criterion>,
    /// Table rows `(quantity, value)` for the Markdown report.
    pub rows: Vec<(String, String)>,
    /// Machine-readable figures for the JSON report.
    pub details: serde_json::Value,
}

impl Serialize for CheckResult {
    /// The fields, with the [`CheckResult::verdict`] as a field of its own.
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Fields<'a> {
            id: &'a str,
            title: &'a str,
            verdict: &'a str,
            passed: bool,
            not_evaluated: &'a Option<String>,
            required: bool,
            summary: &'a str,
            criteria: &'a [Criterion],
            notes: &'a [String],
            rows: &'a [(String, String)],
            details: &'a serde_json::Value,
        }
        Fields {
            id: self.id,
            title: &self.title,
            verdict: self.verdict(),
            passed: self.passed,
            not_evaluated: &self.not_evaluated,
            required: self.required,
            summary: &self.summary,
            criteria: &self.criteria,
            notes: &self.notes,
            rows: &self.rows,
            details: &self.details,
        }
        .serialize(serializer)
    }
}

impl CheckResult {
    /// A failed, not required verdict of `check` with its id and title and nothing else: the
    /// base the checks fill in (`CheckResult { passed, .., ..CheckResult::new(check) }`).
    pub fn new(check: Check) -> Self {
        CheckResult {
            id: check.id(),
            title: check.title().to_owned(),
            passed: false,
            not_evaluated: None,
            required: false,
            summary: String::new(),
            notes: Vec::new(),
            criteria: Vec::new(),
            rows: Vec::new(),
            details: serde_json::Value::Null,
        }
    }

    /// The quantities of the criteria that do not hold, in order.
    pub fn failing(&self) -> Vec<&str> {
        self.criteria
            .iter()
            .filter(|c| !c.holds)
            .map(|c| c.quantity.as_str())
            .collect()
    }

    /// Whether the verdict is its criteria's: a decided check has at least one and passes
    /// exactly when every one holds (a check not evaluated has at least one).
    pub fn verdict_is_its_criteria(&self) -> bool {
        !self.criteria.is_empty()
            && (self.not_evaluated.is_some()
                || self.passed == self.criteria.iter().all(|c| c.holds))
    }

    /// The verdict as reports print it: `pass`, `FAIL` or `NOT EVALUATED`.
    pub fn verdict(&self) -> &'static str {
        if self.passed {
            "pass"
        } else if self.not_evaluated.is_some() {
            "NOT EVALUATED"
        } else {
            "FAIL"
        }
    }
}
