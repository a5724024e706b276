//! What a mission flies: the scenario, the seed tree, the case, the trial and the
//! options of the AEPS case.

use crate::plan::Case;
use crate::scenario::Scenario;
use crate::seeds::Seeds;
use aeps_core::predictor::PowerPredictor;
use serde::{Deserialize, Serialize};

/// Ablations of the AEPS case (DESIGN.md section 4; issue 7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Ablation {
    /// Full AEPS.
    #[default]
    None,
    /// AEPS without capacitor pre-charge.
    NoPrecharge,
    /// AEPS with the oracle predictor (true power, mission wind).
    Oracle,
    /// AEPS with the physics predictor instead of the learned one.
    PhysicsPredictor,
    /// AEPS without the uncertainty reserve.
    NoReserve,
}

impl Ablation {
    /// Every ablation, in documentation order.
    pub const ALL: [Ablation; 5] = [
        Ablation::None,
        Ablation::NoPrecharge,
        Ablation::Oracle,
        Ablation::PhysicsPredictor,
        Ablation::NoReserve,
    ];
    /// The one spelling of the ablation everywhere (command line, summary.json,
    /// trials.csv, tables): kebab-case, as serde writes it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Ablation::None => "none",
            Ablation::NoPrecharge => "no-precharge",
            Ablation::Oracle => "oracle",
            Ablation::PhysicsPredictor => "physics-predictor",
            Ablation::NoReserve => "no-reserve",
        }
    }
}

impl std::fmt::Display for Ablation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Ablation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ablation::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Ablation::ALL.iter().map(|a| a.name()).collect();
                format!("unknown ablation {s:?}: one of {}", names.join(", "))
            })
    }
}

/// What to fly: [`MissionSpec::new`], then the optional settings.
#[derive(Clone, Copy)]
pub struct MissionSpec<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The seed tree (default: the scenario's master seed).
    pub seeds: Seeds,
    /// Which case.
    pub case: Case,
    /// Trial index.
    pub trial: u64,
    /// AEPS ablation.
    pub ablation: Ablation,
    /// The learned predictor for the AEPS case (None: physics predictor).
    pub predictor: Option<&'a dyn PowerPredictor>,
    /// Inject a NaN into the state at this time (s), for fault tests.
    pub inject_fault_at_s: Option<f64>,
}

impl<'a> MissionSpec<'a> {
    /// Trial `trial` of `case` in `scenario`, under the scenario's master seed, with
    /// no ablation, the physics predictor and no injected fault.
    #[must_use]
    pub fn new(scenario: &'a Scenario, case: Case, trial: u64) -> Self {
        MissionSpec {
            scenario,
            seeds: Seeds::new(scenario.master_seed),
            case,
            trial,
            ablation: Ablation::None,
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
    /// With an AEPS ablation.
    #[must_use]
    pub fn ablation(mut self, ablation: Ablation) -> Self {
        self.ablation = ablation;
        self
    }
    /// With a learned predictor for the AEPS case.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ablation_has_one_spelling() {
        for a in Ablation::ALL {
            let serde = serde_json::to_value(a).unwrap();
            assert_eq!(serde.as_str(), Some(a.name()), "serde and name agree");
            assert_eq!(a.to_string(), a.name());
            assert_eq!(a.name().parse::<Ablation>(), Ok(a));
        }
        let e = "NoPrecharge".parse::<Ablation>().unwrap_err();
        assert!(e.contains("no-precharge"), "{e}");
    }
}
