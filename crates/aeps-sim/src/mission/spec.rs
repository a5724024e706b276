//! What a mission flies: the scenario, the seed tree, the case, the trial and the
//! learned predictor of the predicting cases.

use crate::plan::Case;
use crate::scenario::Scenario;
use crate::seeds::Seeds;
use aeps_core::predictor::PowerPredictor;

/// What to fly: [`MissionSpec::new`], then the optional settings.
#[derive(Clone, Copy)]
pub struct MissionSpec<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The seed tree (default: the scenario's master seed).
    pub seeds: Seeds,
    /// Which case (a rung of the ladder or an AEPS variant).
    pub case: Case,
    /// Trial index.
    pub trial: u64,
    /// The learned predictor of the predicting cases (None: the physics predictor).
    /// `aeps:physics` and `oracle` ignore it.
    pub predictor: Option<&'a dyn PowerPredictor>,
    /// Inject a NaN into the state at this time (s), for fault tests.
    pub inject_fault_at_s: Option<f64>,
}

impl<'a> MissionSpec<'a> {
    /// Trial `trial` of `case` in `scenario`, under the scenario's master seed, with
    /// the physics predictor and no injected fault.
    #[must_use]
    pub fn new(scenario: &'a Scenario, case: Case, trial: u64) -> Self {
        MissionSpec {
            scenario,
            seeds: Seeds::new(scenario.master_seed),
            case,
            trial,
            predictor: None,
            inject_fault_at_s: None,
        }
    }
    /// Under another master seed's tree.
    #[must_use]
    pub fn seeds(mut self, seeds: Seeds) -> Self {
        self.seeds = seeds;
        self
    }
    /// With a learned predictor for the predicting cases.
    #[must_use]
    pub fn predictor(mut self, predictor: Option<&'a dyn PowerPredictor>) -> Self {
        self.predictor = predictor;
        self
    }
    /// With a NaN injected into the UAV state from `t_s` on (fault tests).
    #[must_use]
    pub fn inject_fault_at(mut self, t_s: f64) -> Self {
        self.inject_fault_at_s = Some(t_s);
        self
    }
}
