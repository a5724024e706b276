//! Every public entry point of aeps-core is total: driven with values from the whole
//! `f64` range (NaN, infinities, subnormals, extremes; no filter on finiteness) it
//! never panics, never returns NaN or an infinity, and does what its documentation
//! says for bad inputs (an `Err`, a safe value, a fault flag). [`COVERED`] names
//! every public function, trait method and trait impl with the property that drives
//! it; `every_public_entry_point_is_covered` reads `src/` and fails when one is added
//! without a property (or a listed one is gone).

use aeps_core::battery::{Battery, BatteryConfig, MAX_OCV_POINTS, Table};
use aeps_core::bus::{BusState, BusStep, PowerBus, PowerSystemConfig};
use aeps_core::ems::{
    EnergyStrategy, PredictiveConfig, PredictiveStrategy, ProfileView, RuleBasedConfig,
    RuleBasedStrategy,
};
use aeps_core::envelope::{MAX_ACCELERATION_MPS2, MAX_POWER_W};
use aeps_core::error::{CoreError, Expected, FieldPath};
use aeps_core::feasibility::check_hover_feasible;
use aeps_core::fuel_cell::{FuelCell, FuelCellConfig};
use aeps_core::math::Vec3;
use aeps_core::metrics::{
    AgilityConfig, ComplexityAccumulator, ComplexityConfig, MissionMetrics, PowerAccumulator,
    RunningStats, menger_curvature,
};
use aeps_core::power_motion::PowerMotion;
use aeps_core::predictor::{
    Knot, KnotFeatures, OraclePredictor, PhysicsPredictor, PowerEstimate, PowerPredictor,
    knot_curvature, knot_features, paper_label_w, trajectory_features,
};
use aeps_core::propulsion::{
    AnyPowerModel, FlightState, LiuConfig, LiuModel, PowerModel, PowerModelConfig, ZengConfig,
    ZengModel,
};
use aeps_core::ultracapacitor::{
    CapacitorPart, PartConflict, SHIPPED_PART, Ultracapacitor, UltracapacitorConfig,
};
use aeps_core::wind::{NoWind, TurbulentWind, WindConfig, WindField};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// Cases per property.
const CASES: u32 = 256;
/// Cases of the properties that run sequences of steps.
const SEQUENCE_CASES: u32 = 128;

/// Every public entry point and the property that covers it.
const COVERED: &[(&str, &str)] = &[
    // math
    ("Vec3::new", "vec3_is_ieee_arithmetic"),
    ("Vec3::from_array", "vec3_is_ieee_arithmetic"),
    ("Vec3::to_array", "vec3_is_ieee_arithmetic"),
    ("Vec3::dot", "vec3_is_ieee_arithmetic"),
    ("Vec3::cross", "vec3_is_ieee_arithmetic"),
    ("Vec3::norm_squared", "vec3_is_ieee_arithmetic"),
    ("Vec3::norm", "vec3_is_ieee_arithmetic"),
    ("Vec3::horizontal_norm", "vec3_is_ieee_arithmetic"),
    ("Vec3::normalized", "vec3_is_ieee_arithmetic"),
    ("Vec3::distance", "vec3_is_ieee_arithmetic"),
    ("Vec3::is_finite", "vec3_is_ieee_arithmetic"),
    ("Vec3 as Add", "vec3_is_ieee_arithmetic"),
    ("Vec3 as AddAssign", "vec3_is_ieee_arithmetic"),
    ("Vec3 as Sub", "vec3_is_ieee_arithmetic"),
    ("Vec3 as SubAssign", "vec3_is_ieee_arithmetic"),
    ("Vec3 as Mul", "vec3_is_ieee_arithmetic"),
    ("f64 as Mul", "vec3_is_ieee_arithmetic"),
    ("Vec3 as Div", "vec3_is_ieee_arithmetic"),
    ("Vec3 as Neg", "vec3_is_ieee_arithmetic"),
    // error
    ("FieldPath::new", "errors_format_and_nest"),
    ("FieldPath::within", "errors_format_and_nest"),
    ("FieldPath::segments", "errors_format_and_nest"),
    ("FieldPath as Display", "errors_format_and_nest"),
    ("FieldPath as Debug", "errors_format_and_nest"),
    ("Expected as Display", "errors_format_and_nest"),
    ("CoreError::within", "errors_format_and_nest"),
    ("CoreError::field", "errors_format_and_nest"),
    // propulsion
    ("FlightState::hover", "power_models_are_total"),
    ("FlightState::level", "power_models_are_total"),
    ("FlightState::air_velocity", "power_models_are_total"),
    ("PowerModel::mass_kg", "power_models_are_total"),
    ("PowerModel::body_force_n", "power_models_are_total"),
    ("PowerModel::power_at_thrust_w", "power_models_are_total"),
    ("PowerModel::thrust_vector_n", "power_models_are_total"),
    ("PowerModel::power_w", "power_models_are_total"),
    ("&M as PowerModel", "power_models_are_total"),
    ("ZengConfig as Default", "power_models_are_total"),
    ("ZengConfig::validate", "power_models_are_total"),
    ("ZengModel::new", "power_models_are_total"),
    ("ZengModel::table_i", "power_models_are_total"),
    ("ZengModel::p0_w", "power_models_are_total"),
    ("ZengModel::pi_w", "power_models_are_total"),
    ("ZengModel::v0_mps", "power_models_are_total"),
    ("ZengModel::level_power_w", "power_models_are_total"),
    ("ZengModel as PowerModel", "power_models_are_total"),
    ("LiuConfig as Default", "power_models_are_total"),
    ("LiuConfig::validate", "power_models_are_total"),
    ("LiuModel::new", "power_models_are_total"),
    ("LiuModel::iris_plus", "power_models_are_total"),
    ("LiuModel::config", "power_models_are_total"),
    ("LiuModel as PowerModel", "power_models_are_total"),
    ("PowerModelConfig as Default", "power_models_are_total"),
    ("PowerModelConfig::validate", "power_models_are_total"),
    (
        "PowerModelConfig::with_added_mass",
        "capacitor_parts_are_total",
    ),
    ("AnyPowerModel::new", "power_models_are_total"),
    ("AnyPowerModel as TryFrom", "power_models_are_total"),
    ("AnyPowerModel as PowerModel", "power_models_are_total"),
    // power_motion
    ("MotionFaults::any", "power_motion_is_total_and_safe"),
    ("PowerMotion::new", "power_motion_is_total_and_safe"),
    ("PowerMotion::model", "power_motion_is_total_and_safe"),
    (
        "PowerMotion::base_thrust_n",
        "power_motion_is_total_and_safe",
    ),
    (
        "PowerMotion::max_thrust_n",
        "power_motion_is_total_and_safe",
    ),
    (
        "PowerMotion::power_for_acceleration_w",
        "power_motion_is_total_and_safe",
    ),
    (
        "PowerMotion::max_acceleration",
        "power_motion_is_total_and_safe",
    ),
    (
        "PowerMotion::thrust_margin_n",
        "power_motion_is_total_and_safe",
    ),
    (
        "PowerMotion::clip_acceleration",
        "power_motion_is_total_and_safe",
    ),
    // battery
    ("Table::from_slice", "battery_is_total"),
    ("Table::as_slice", "battery_is_total"),
    ("BatteryConfig as Default", "battery_is_total"),
    ("BatteryConfig::pybamm_cell", "battery_is_total"),
    ("BatteryConfig::validate", "battery_is_total"),
    ("BatteryConfig::nominal_energy_wh", "battery_is_total"),
    ("Battery::new", "battery_is_total"),
    ("Battery::config", "battery_is_total"),
    ("Battery::soc", "battery_is_total"),
    ("Battery::ah_out", "battery_is_total"),
    ("Battery::cell_ocv_v", "battery_is_total"),
    ("Battery::terminal_voltage_v", "battery_is_total"),
    ("Battery::cell_voltage_v", "battery_is_total"),
    ("Battery::max_discharge_terminal_w", "battery_is_total"),
    ("Battery::max_charge_terminal_w", "battery_is_total"),
    ("Battery::step_power", "battery_is_total"),
    ("Battery::step_current", "battery_is_total"),
    // fuel cell
    ("FuelCellConfig as Default", "fuel_cell_is_total"),
    ("FuelCellConfig::validate", "fuel_cell_is_total"),
    ("FuelCellConfig::hydrogen_capacity_g", "fuel_cell_is_total"),
    ("FuelCell::new", "fuel_cell_is_total"),
    ("FuelCell::config", "fuel_cell_is_total"),
    ("FuelCell::stack_voltage_v", "fuel_cell_is_total"),
    ("FuelCell::power_w", "fuel_cell_is_total"),
    ("FuelCell::hydrogen_used_g", "fuel_cell_is_total"),
    ("FuelCell::hydrogen_fraction", "fuel_cell_is_total"),
    ("FuelCell::max_bus_w", "fuel_cell_is_total"),
    ("FuelCell::step_bus_power", "fuel_cell_is_total"),
    // capacitor parts
    ("CapacitorPart::name", "capacitor_parts_are_total"),
    ("CapacitorPart::from_name", "capacitor_parts_are_total"),
    ("CapacitorPart::cell", "capacitor_parts_are_total"),
    ("CapacitorPart::choices", "capacitor_parts_are_total"),
    ("CapacitorPart::has_datasheet", "capacitor_parts_are_total"),
    ("CapacitorPart as Display", "capacitor_parts_are_total"),
    ("CellSpec::module", "capacitor_parts_are_total"),
    ("ModuleSpec::fields", "capacitor_parts_are_total"),
    ("PartConflict as Display", "capacitor_parts_are_total"),
    ("UltracapacitorConfig::module", "capacitor_parts_are_total"),
    (
        "UltracapacitorConfig::from_part",
        "capacitor_parts_are_total",
    ),
    (
        "UltracapacitorConfig::mass_change_kg",
        "capacitor_parts_are_total",
    ),
    (
        "UltracapacitorConfig as TryFrom",
        "capacitor_parts_are_total",
    ),
    // ultracapacitor
    ("UltracapacitorConfig as Default", "ultracapacitor_is_total"),
    ("UltracapacitorConfig::validate", "ultracapacitor_is_total"),
    (
        "UltracapacitorConfig::usable_energy_j",
        "ultracapacitor_is_total",
    ),
    (
        "UltracapacitorConfig::deliverable_w_at",
        "ultracapacitor_is_total",
    ),
    ("Ultracapacitor::new", "ultracapacitor_is_total"),
    ("Ultracapacitor::config", "ultracapacitor_is_total"),
    ("Ultracapacitor::set_soc", "ultracapacitor_is_total"),
    ("Ultracapacitor::voltage_v", "ultracapacitor_is_total"),
    ("Ultracapacitor::soc", "ultracapacitor_is_total"),
    ("Ultracapacitor::energy_j", "ultracapacitor_is_total"),
    ("Ultracapacitor::headroom_j", "ultracapacitor_is_total"),
    (
        "Ultracapacitor::max_discharge_terminal_w",
        "ultracapacitor_is_total",
    ),
    (
        "Ultracapacitor::max_charge_terminal_w",
        "ultracapacitor_is_total",
    ),
    ("Ultracapacitor::step_power", "ultracapacitor_is_total"),
    // bus
    (
        "PowerSystemConfig::validate",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "PowerSystemConfig::budget",
        "bus_is_total_on_the_callers_clock",
    ),
    ("BusState::t_s", "bus_is_total_on_the_callers_clock"),
    ("BusState::dt_s", "bus_is_total_on_the_callers_clock"),
    ("BusState::p_max_w", "bus_is_total_on_the_callers_clock"),
    (
        "BusState::fuel_cell_max_w",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::battery_max_w",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::battery_max_charge_w",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::capacitor_max_w",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::capacitor_max_charge_w",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::capacitor_energy_j",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::capacitor_capacity_j",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::capacitor_efficiency",
        "bus_is_total_on_the_callers_clock",
    ),
    (
        "BusState::capacitor_soc",
        "bus_is_total_on_the_callers_clock",
    ),
    ("BusState::battery_soc", "bus_is_total_on_the_callers_clock"),
    ("BusState::cells_max_w", "bus_is_total_on_the_callers_clock"),
    ("BusState::bus_max_w", "bus_is_total_on_the_callers_clock"),
    ("BusFaults::any", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::new", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::config", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::fuel_cell", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::battery", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::capacitor", "bus_is_total_on_the_callers_clock"),
    (
        "PowerBus::capacitor_mut",
        "bus_is_total_on_the_callers_clock",
    ),
    ("PowerBus::time_s", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::state", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::step", "bus_is_total_on_the_callers_clock"),
    ("PowerBus::step_dt", "bus_is_total_on_the_callers_clock"),
    // ems
    ("ProfileView::new", "profiles_and_strategies_are_total"),
    ("ProfileView::knots", "profiles_and_strategies_are_total"),
    (
        "ProfileView::estimates",
        "profiles_and_strategies_are_total",
    ),
    ("ProfileView::len", "profiles_and_strategies_are_total"),
    ("ProfileView::is_empty", "profiles_and_strategies_are_total"),
    (
        "ProfileView::deficit_energy_j",
        "profiles_and_strategies_are_total",
    ),
    (
        "ProfileView::first_deficit_time_s",
        "profiles_and_strategies_are_total",
    ),
    ("ProfileView::peak_w", "profiles_and_strategies_are_total"),
    ("EnergyStrategy::name", "profiles_and_strategies_are_total"),
    (
        "EnergyStrategy::allocate",
        "profiles_and_strategies_are_total",
    ),
    (
        "EnergyStrategy::set_prediction",
        "profiles_and_strategies_are_total",
    ),
    (
        "EnergyStrategy::precharge_target_j",
        "profiles_and_strategies_are_total",
    ),
    (
        "EnergyStrategy::projected_capacitor_energy_j",
        "profiles_and_strategies_are_total",
    ),
    (
        "EnergyStrategy::projected_without_precharge_j",
        "profiles_and_strategies_are_total",
    ),
    (
        "EnergyStrategy::reserve",
        "profiles_and_strategies_are_total",
    ),
    (
        "RuleBasedConfig as Default",
        "profiles_and_strategies_are_total",
    ),
    (
        "RuleBasedConfig::validate",
        "profiles_and_strategies_are_total",
    ),
    (
        "RuleBasedStrategy::new",
        "profiles_and_strategies_are_total",
    ),
    (
        "RuleBasedStrategy::config",
        "profiles_and_strategies_are_total",
    ),
    (
        "RuleBasedStrategy as EnergyStrategy",
        "profiles_and_strategies_are_total",
    ),
    (
        "PredictiveConfig as Default",
        "profiles_and_strategies_are_total",
    ),
    (
        "PredictiveConfig::validate",
        "profiles_and_strategies_are_total",
    ),
    (
        "PredictiveStrategy::new",
        "profiles_and_strategies_are_total",
    ),
    (
        "PredictiveStrategy::config",
        "profiles_and_strategies_are_total",
    ),
    (
        "PredictiveStrategy::target_for",
        "profiles_and_strategies_are_total",
    ),
    (
        "PredictiveStrategy::precharge_power_w",
        "profiles_and_strategies_are_total",
    ),
    (
        "PredictiveStrategy as EnergyStrategy",
        "profiles_and_strategies_are_total",
    ),
    // predictor
    ("PowerPredictor::name", "predictors_are_total"),
    ("PowerPredictor::estimate", "predictors_are_total"),
    ("PowerPredictor::predict", "predictors_are_total"),
    ("KnotFeatures::to_array", "predictors_are_total"),
    ("PowerSample::mission_id", "predictors_are_total"),
    ("predictor::knot_curvature", "predictors_are_total"),
    ("predictor::trajectory_features", "predictors_are_total"),
    ("predictor::knot_features", "predictors_are_total"),
    ("predictor::paper_label_w", "predictors_are_total"),
    ("PhysicsPredictor::new", "predictors_are_total"),
    ("PhysicsPredictor::with_error", "predictors_are_total"),
    ("PhysicsPredictor as PowerPredictor", "predictors_are_total"),
    ("OraclePredictor::new", "predictors_are_total"),
    ("OraclePredictor::with_error_of", "predictors_are_total"),
    ("OraclePredictor as PowerPredictor", "predictors_are_total"),
    // metrics
    ("ComplexityConfig as Default", "metrics_are_total"),
    ("ComplexityConfig::validate", "metrics_are_total"),
    ("metrics::menger_curvature", "metrics_are_total"),
    ("RunningStats::push", "metrics_are_total"),
    ("RunningStats::variance", "metrics_are_total"),
    ("ComplexityAccumulator::new", "metrics_are_total"),
    ("ComplexityAccumulator::push", "metrics_are_total"),
    ("ComplexityAccumulator::stats", "metrics_are_total"),
    ("ComplexityAccumulator::length_m", "metrics_are_total"),
    ("AgilityConfig as Default", "metrics_are_total"),
    ("AgilityConfig::validate", "metrics_are_total"),
    ("AgilityConfig::power_reference", "metrics_are_total"),
    ("AgilityConfig::agility", "metrics_are_total"),
    ("PowerAccumulator::push", "metrics_are_total"),
    ("PowerAccumulator::mean_w", "metrics_are_total"),
    ("MissionMetrics::from_parts", "metrics_are_total"),
    // wind
    ("WindField::wind_at", "wind_is_total"),
    ("&W as WindField", "wind_is_total"),
    ("NoWind as WindField", "wind_is_total"),
    ("WindConfig as Default", "wind_is_total"),
    ("WindConfig::validate", "wind_is_total"),
    ("TurbulentWind::new", "wind_is_total"),
    ("TurbulentWind as WindField", "wind_is_total"),
    // feasibility
    ("feasibility::check_hover_feasible", "hover_check_is_total"),
];

/// Cases each property runs.
const PROPERTY_CASES: &[(&str, u32)] = &[
    ("vec3_is_ieee_arithmetic", CASES),
    ("errors_format_and_nest", CASES),
    ("power_models_are_total", CASES),
    ("power_motion_is_total_and_safe", CASES),
    ("battery_is_total", SEQUENCE_CASES),
    ("fuel_cell_is_total", SEQUENCE_CASES),
    ("ultracapacitor_is_total", SEQUENCE_CASES),
    ("capacitor_parts_are_total", CASES),
    ("bus_is_total_on_the_callers_clock", SEQUENCE_CASES),
    ("profiles_and_strategies_are_total", CASES),
    ("predictors_are_total", CASES),
    ("metrics_are_total", CASES),
    ("wind_is_total", CASES),
    ("hover_check_is_total", CASES),
];

// ---------------------------------------------------------------- generators

/// Values a test of totality must survive, beside random ones.
const SPECIAL: [f64; 16] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    f64::MAX,
    f64::MIN,
    1e-300,
    1e300,
    -1e300,
    f64::EPSILON,
    1.0,
    -1.0,
];

/// The whole `f64` range (NaN and infinities included), the special values, and the
/// physical range where the models do their work.
fn f() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::num::f64::ANY,
        2 => prop::sample::select(SPECIAL.to_vec()),
        3 => -1e3f64..1e3,
        1 => 0.0f64..1.0,
    ]
}

fn v3() -> impl Strategy<Value = Vec3> {
    (f(), f(), f()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Mostly physical vectors, sometimes anything.
fn v3_physical(scale: f64) -> impl Strategy<Value = Vec3> {
    prop_oneof![
        4 => (-scale..scale, -scale..scale, -scale..scale).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
        1 => v3(),
    ]
}

/// Changes to a configuration: up to three fields (by index) set to any value.
fn edits(fields: usize) -> impl Strategy<Value = Vec<(usize, f64)>> {
    prop::collection::vec((0..fields, f()), 0..3)
}

fn state() -> impl Strategy<Value = FlightState> {
    (v3_physical(20.0), v3_physical(20.0), v3_physical(5.0)).prop_map(
        |(velocity, acceleration, wind)| FlightState {
            velocity,
            acceleration,
            wind,
        },
    )
}

fn knot() -> impl Strategy<Value = Knot> {
    (f(), v3(), v3(), v3()).prop_map(|(t_s, position, velocity, acceleration)| Knot {
        t_s,
        position,
        velocity,
        acceleration,
    })
}

/// Plans: in time order with physical values, or anything.
fn knots() -> impl Strategy<Value = Vec<Knot>> {
    prop_oneof![
        2 => (-1e4f64..1e4, v3_physical(8.0), v3_physical(15.0), 0usize..45).prop_map(
            |(t0, v, a, n)| {
                (0..n)
                    .map(|i| {
                        let dt = 0.1 * i as f64;
                        Knot {
                            t_s: t0 + dt,
                            position: v * dt,
                            velocity: v,
                            acceleration: if (10..20).contains(&i) { a } else { Vec3::ZERO },
                        }
                    })
                    .collect()
            }
        ),
        1 => prop::collection::vec(knot(), 0..8),
    ]
}

fn estimates(n: usize) -> impl Strategy<Value = Vec<PowerEstimate>> {
    prop_oneof![
        3 => prop::collection::vec((0.0f64..800.0, 0.0f64..40.0), n..=n),
        1 => prop::collection::vec((f(), f()), n..=n),
    ]
    .prop_map(|v| {
        v.into_iter()
            .map(|(mean_w, std_w)| PowerEstimate { mean_w, std_w })
            .collect()
    })
}

// ---------------------------------------------------------------- helpers

fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

fn finite_v(v: Vec3) -> bool {
    v.is_finite()
}

fn same_bits(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn same_v(a: Vec3, b: Vec3) -> bool {
    same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z)
}

/// A valid bus state to hand to strategies: the default bus after `steps` steps.
fn bus_state(cap_soc: f64, steps: u32, dt: f64) -> BusState {
    let mut cfg = PowerSystemConfig::default();
    cfg.ultracapacitor.initial_soc = cap_soc.clamp(0.0, 1.0);
    let mut bus = PowerBus::new(&cfg, 0.0).expect("valid");
    let mut rule = RuleBasedStrategy::new(RuleBasedConfig::default()).expect("valid");
    for k in 1..=steps {
        bus.step(
            f64::from(k) * 0.01,
            100.0 + 40.0 * f64::from(k % 7),
            &mut rule,
        )
        .expect("clock advances");
    }
    bus.state(dt)
}

fn check_state(st: &BusState) -> Result<(), TestCaseError> {
    let v = [
        st.t_s(),
        st.dt_s(),
        st.p_max_w(),
        st.fuel_cell_max_w(),
        st.battery_max_w(),
        st.battery_max_charge_w(),
        st.capacitor_max_w(),
        st.capacitor_max_charge_w(),
        st.capacitor_energy_j(),
        st.capacitor_capacity_j(),
        st.capacitor_efficiency(),
        st.capacitor_soc(),
        st.battery_soc(),
        st.cells_max_w(),
        st.bus_max_w(),
    ];
    prop_assert!(finite(&v), "{st:?}");
    prop_assert!(v[3..9].iter().all(|x| *x >= 0.0), "{st:?}");
    prop_assert!((0.0..=1.0).contains(&st.capacitor_soc()));
    prop_assert!((0.0..=1.0).contains(&st.battery_soc()));
    if st.dt_s() == 0.0 {
        prop_assert_eq!(st.bus_max_w(), 0.0);
    }
    Ok(())
}

fn check_step(s: &BusStep, load: f64) -> Result<(), TestCaseError> {
    let v = [
        s.t_s,
        s.dt_s,
        s.load_w,
        s.fuel_cell_w,
        s.battery_w,
        s.capacitor_w,
        s.to_load_w,
        s.unmet_w,
        s.converter_loss_w,
        s.source_loss_w,
        s.dumped_w,
        s.terminal_w[0],
        s.terminal_w[1],
        s.terminal_w[2],
    ];
    prop_assert!(finite(&v), "{s:?}");
    prop_assert!(s.to_load_w >= 0.0 && s.to_load_w <= s.load_w, "{s:?}");
    prop_assert!(s.unmet_w >= 0.0);
    prop_assert_eq!(s.faults.load_not_finite, !load.is_finite());
    prop_assert_eq!(s.faults.load_negative, load < 0.0);
    prop_assert_eq!(
        s.faults.load_beyond_envelope,
        load.is_finite() && load > MAX_POWER_W
    );
    prop_assert_eq!(
        s.faults.any(),
        s.faults.load_not_finite
            || s.faults.load_negative
            || s.faults.load_beyond_envelope
            || s.faults.allocation_not_finite
    );
    if load.is_finite() {
        prop_assert_eq!(s.load_w, load.clamp(0.0, MAX_POWER_W));
        prop_assert!(
            (s.to_load_w + s.unmet_w - s.load_w).abs() <= 1e-9 * s.load_w.max(1.0)
                || s.dumped_w > 0.0,
            "{s:?}"
        );
    } else {
        prop_assert_eq!(s.to_load_w, 0.0);
        prop_assert_eq!(s.unmet_w, s.load_w);
    }
    Ok(())
}

// ---------------------------------------------------------------- properties

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    /// Vec3 is plain IEEE arithmetic: every operation is its component formula, bit
    /// for bit; finite inputs within 1e150 give finite outputs.
    #[test]
    fn vec3_is_ieee_arithmetic(a in v3(), b in v3(), s in f()) {
        prop_assert!(same_v(Vec3::from_array(a.to_array()), a));
        prop_assert!(same_v(Vec3::new(a.x, a.y, a.z), a));
        let dot = a.x * b.x + a.y * b.y + a.z * b.z;
        prop_assert!(same_bits(a.dot(b), dot));
        prop_assert!(same_bits(a.norm_squared(), a.dot(a)));
        prop_assert!(same_bits(a.norm(), a.dot(a).sqrt()));
        prop_assert!(same_bits(a.horizontal_norm(), (a.x * a.x + a.y * a.y).sqrt()));
        prop_assert!(same_bits(a.distance(b), (a - b).norm()));
        let c = a.cross(b);
        prop_assert!(same_bits(c.x, a.y * b.z - a.z * b.y));
        prop_assert!(same_v(a + b, Vec3::new(a.x + b.x, a.y + b.y, a.z + b.z)));
        prop_assert!(same_v(a - b, Vec3::new(a.x - b.x, a.y - b.y, a.z - b.z)));
        prop_assert!(same_v(a * s, Vec3::new(a.x * s, a.y * s, a.z * s)));
        prop_assert!(same_v(s * a, a * s));
        prop_assert!(same_v(a / s, Vec3::new(a.x / s, a.y / s, a.z / s)));
        prop_assert!(same_v(-a, Vec3::new(-a.x, -a.y, -a.z)));
        let (mut p, mut q) = (a, a);
        p += b;
        q -= b;
        prop_assert!(same_v(p, a + b) && same_v(q, a - b));
        prop_assert_eq!(a.is_finite(), a.x.is_finite() && a.y.is_finite() && a.z.is_finite());
        match a.normalized() {
            Some(u) => prop_assert!(u.is_finite() && (u.norm() - 1.0).abs() < 1e-12),
            None => prop_assert!(!(a.norm() > 1e-12 && a.norm().is_finite())),
        }
        let small = |v: Vec3| v.to_array().iter().all(|x| x.abs() <= 1e150);
        if small(a) && small(b) {
            prop_assert!(a.dot(b).is_finite() && a.cross(b).is_finite() && a.distance(b).is_finite());
        }
    }

    /// Error paths nest and every error formats without panicking.
    #[test]
    fn errors_format_and_nest(value in f(), lo in f(), hi in f(), n in 0usize..6) {
        let mut path = FieldPath::new("max_power_w");
        let sections = ["power", "battery", "a", "b", "c", "d"];
        for s in sections.iter().take(n) {
            path = path.within(s);
        }
        let segs = path.segments();
        prop_assert_eq!(segs.len(), (n + 1).min(4));
        prop_assert_eq!(*segs.last().unwrap(), "max_power_w");
        prop_assert_eq!(path.to_string(), segs.join("."));
        let debug = format!("{:?}", path);
        prop_assert!(debug.contains(&path.to_string()));
        let expected = Expected::Range { lo, hi, lo_open: n % 2 == 0 };
        prop_assert!(expected.to_string().starts_with("in "));
        prop_assert_eq!(Expected::Relation("< x").to_string(), "< x");
        let e = CoreError::OutOfRange { field: FieldPath::new("x"), expected, value };
        let inner = e.clone().within("cfg");
        prop_assert_eq!(inner.field().map(|f| f.to_string()), Some("cfg.x".to_string()));
        prop_assert!(inner.to_string().starts_with("cfg.x must be "));
        let other = CoreError::TimeNotIncreasing { t_s: value, bus_t_s: lo };
        prop_assert_eq!(format!("{:?}", other.clone().within("cfg")), format!("{:?}", other));
        prop_assert!(other.field().is_none() && !other.to_string().is_empty());
    }

    /// Power models: constructors accept exactly what `validate` accepts; every
    /// model output is finite for any state, non-negative, and increasing in thrust.
    #[test]
    fn power_models_are_total(
        liu_edits in edits(7),
        zeng_edits in edits(11),
        s in state(),
        wild in (v3(), v3(), v3()),
        thrust in (f(), f()),
        speed in f(),
    ) {
        prop_assert!(LiuConfig::default().validate().is_ok());
        prop_assert!(ZengConfig::default().validate().is_ok());
        prop_assert!(PowerModelConfig::default().validate().is_ok());
        let mut liu = LiuConfig::default();
        for &(i, v) in &liu_edits {
            let f = [&mut liu.mass_kg, &mut liu.k1, &mut liu.k2, &mut liu.c2, &mut liu.c3, &mut liu.c4, &mut liu.c5];
            *f.into_iter().nth(i).unwrap() = v;
        }
        let mut zeng = ZengConfig::default();
        for &(i, v) in &zeng_edits {
            let z = &mut zeng;
            let f = [&mut z.weight_n, &mut z.air_density_kg_m3, &mut z.rotor_radius_m, &mut z.disc_area_m2,
                &mut z.blade_angular_velocity_rad_s, &mut z.tip_speed_mps, &mut z.solidity,
                &mut z.fuselage_drag_ratio, &mut z.induced_correction, &mut z.profile_drag_coefficient,
                &mut z.efficiency];
            *f.into_iter().nth(i).unwrap() = v;
        }
        let liu_ok = liu.validate().is_ok();
        prop_assert_eq!(LiuModel::new(liu).is_ok(), liu_ok);
        prop_assert_eq!(LiuModel::iris_plus(liu.mass_kg).is_ok(),
            LiuConfig { mass_kg: liu.mass_kg, ..LiuConfig::default() }.validate().is_ok());
        prop_assert_eq!(ZengModel::new(zeng).is_ok(), zeng.validate().is_ok());
        let any_liu = PowerModelConfig::Liu(liu);
        prop_assert_eq!(AnyPowerModel::new(&any_liu).is_ok(), liu_ok);
        prop_assert_eq!(AnyPowerModel::try_from(&PowerModelConfig::Zeng(zeng)).is_ok(), zeng.validate().is_ok());
        prop_assert_eq!(any_liu.validate().is_ok(), liu_ok);
        if let Err(e) = LiuModel::new(liu) {
            prop_assert!(e.field().is_some(), "{e}");
        }
        let liu_m = LiuModel::new(liu).unwrap_or_else(|_| LiuModel::iris_plus(0.9).unwrap());
        prop_assert_eq!(liu_m.config().validate(), Ok(()));
        let zeng_m = ZengModel::new(zeng).unwrap_or_else(|_| ZengModel::table_i());
        prop_assert!(finite(&[zeng_m.p0_w(), zeng_m.pi_w(), zeng_m.v0_mps(), zeng_m.level_power_w(speed)]));
        prop_assert!(same_bits(FlightState::level(speed).velocity.x, speed));
        prop_assert_eq!(FlightState::hover(), FlightState::default());
        let wild = FlightState { velocity: wild.0, acceleration: wild.1, wind: wild.2 };
        prop_assert!(same_v(wild.air_velocity(), wild.velocity - wild.wind));
        let models = [
            AnyPowerModel::Liu(liu_m),
            AnyPowerModel::Zeng(zeng_m),
            AnyPowerModel::Liu(LiuModel::iris_plus(0.9).unwrap()),
        ];
        for m in &models {
            let by_ref: &dyn PowerModel = &m;
            for st in [s, wild] {
                prop_assert!(m.mass_kg().is_finite() && m.mass_kg() > 0.0);
                prop_assert!(finite_v(m.body_force_n(st.air_velocity())));
                prop_assert!(finite_v(m.thrust_vector_n(&st)));
                let p = m.power_w(&st);
                prop_assert!(p.is_finite() && p >= 0.0, "{p} for {st:?}");
                prop_assert!(same_bits(by_ref.power_w(&st), p));
                let (t1, t2) = thrust;
                let (lo, hi) = if t1 <= t2 { (t1, t2) } else { (t2, t1) };
                let (p1, p2) = (m.power_at_thrust_w(lo, st.air_velocity()), m.power_at_thrust_w(hi, st.air_velocity()));
                prop_assert!(p1.is_finite() && p2.is_finite() && p1 >= 0.0);
                if !(lo.is_nan() || hi.is_nan()) {
                    prop_assert!(p1 <= p2, "not increasing: {lo} -> {p1}, {hi} -> {p2}");
                }
            }
        }
    }

    /// The power-motion relation: finite for any input; a NaN or infinite command
    /// or power holds (zero acceleration); the power of every result is at most the
    /// power given (unless even zero thrust costs more).
    #[test]
    fn power_motion_is_total_and_safe(
        s in state(),
        command in prop_oneof![3 => v3_physical(40.0), 1 => v3()],
        power in prop_oneof![3 => 0.0f64..700.0, 1 => f()],
        dir in v3(),
        zeng in any::<bool>(),
    ) {
        let model = if zeng {
            AnyPowerModel::Zeng(ZengModel::table_i())
        } else {
            AnyPowerModel::Liu(LiuModel::iris_plus(0.9).unwrap())
        };
        let pm = PowerMotion::new(&model);
        prop_assert_eq!(pm.model().mass_kg(), model.mass_kg());
        let b = pm.base_thrust_n(&s);
        prop_assert!(finite_v(b));
        let t = pm.max_thrust_n(power, &s);
        prop_assert!(t.is_finite() && t >= 0.0);
        // The air velocity the models see: velocity and wind limited to the envelope.
        let lim = |v: Vec3| {
            let l = |x: f64| if x.is_nan() { 0.0 } else { x.clamp(-1e3, 1e3) };
            Vec3::new(l(v.x), l(v.y), l(v.z))
        };
        let air = lim(s.velocity) - lim(s.wind);
        if !(power.is_finite() && power > 0.0) {
            prop_assert_eq!(t, 0.0);
        } else if t > 0.0 {
            prop_assert!(model.power_at_thrust_w(t, air) <= power);
        }
        prop_assert!(pm.thrust_margin_n(power, &s).is_finite());
        let p_cmd = pm.power_for_acceleration_w(command, &s);
        prop_assert!(p_cmd.is_finite() && p_cmd >= 0.0);
        if let Some(a) = pm.max_acceleration(power, &s, dir) {
            prop_assert!(a.is_finite() && a >= 0.0);
            let d = dir.normalized().unwrap_or_else(|| {
                let m = dir.x.abs().max(dir.y.abs()).max(dir.z.abs());
                (dir / m).normalized().unwrap()
            });
            prop_assert!(pm.power_for_acceleration_w(d * a, &s) <= power);
        }
        let c = pm.clip_acceleration(command, power, &s);
        prop_assert!(finite_v(c.accel), "{c:?}");
        prop_assert_eq!(c.faults.command_not_finite, !command.is_finite());
        prop_assert_eq!(c.faults.power_not_finite, !power.is_finite());
        prop_assert_eq!(c.faults.state_not_finite, !(s.velocity.is_finite() && s.wind.is_finite()));
        prop_assert_eq!(c.faults.any(), c.faults.command_not_finite || c.faults.power_not_finite || c.faults.state_not_finite);
        if !power.is_finite() {
            prop_assert_eq!(c.accel, Vec3::ZERO);
            prop_assert!(!c.clipped);
        } else {
            let used = pm.power_for_acceleration_w(c.accel, &s);
            let free_fall = pm.power_for_acceleration_w(-b / model.mass_kg(), &s);
            prop_assert!(used <= power || free_fall > power, "{used} W > {power} W for {c:?}");
            let limited = if command.is_finite() {
                Vec3::new(
                    command.x.clamp(-MAX_ACCELERATION_MPS2, MAX_ACCELERATION_MPS2),
                    command.y.clamp(-MAX_ACCELERATION_MPS2, MAX_ACCELERATION_MPS2),
                    command.z.clamp(-MAX_ACCELERATION_MPS2, MAX_ACCELERATION_MPS2),
                )
            } else {
                Vec3::ZERO
            };
            if !c.clipped {
                prop_assert!(same_v(c.accel, limited));
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(SEQUENCE_CASES))]

    /// Battery: Ok exactly when valid; steps with any request and length stay
    /// finite, keep SOC in [0, 1] and flag what the docs say.
    #[test]
    fn battery_is_total(
        e in edits(14),
        table in prop::collection::vec(f(), 0..30),
        steps in prop::collection::vec((f(), f(), prop_oneof![3 => 0.001f64..10.0, 1 => f()]), 1..40),
        probe in f(),
    ) {
        prop_assert!(BatteryConfig::default().validate().is_ok());
        prop_assert!(BatteryConfig::pybamm_cell().validate().is_ok());
        match Table::from_slice(&table) {
            Some(t) => {
                prop_assert!(table.len() <= MAX_OCV_POINTS);
                prop_assert!(t.as_slice().iter().zip(&table).all(|(a, b)| same_bits(*a, *b)));
            }
            None => prop_assert!(table.len() > MAX_OCV_POINTS),
        }
        let mut cfg = BatteryConfig::default();
        for &(i, v) in &e {
            match i {
                0 => cfg.series_cells = if v.is_finite() { v.abs().min(2e4) as u32 } else { 0 },
                1 => cfg.parallel_cells = if v.is_finite() { v.abs().min(2e4) as u32 } else { 0 },
                2 => cfg.capacity_mah = v,
                3 => cfg.r0_ohm = v,
                4 => cfg.r1_ohm = v,
                5 => cfg.c1_f = v,
                6 => cfg.initial_soc = v,
                7 => cfg.max_power_w = v,
                8 => cfg.max_current_a = v,
                9 => cfg.max_charge_current_a = v,
                10 => cfg.min_cell_voltage_v = v,
                11 => cfg.max_cell_voltage_v = v,
                12 => cfg.converter_efficiency = v,
                _ => cfg.ocv_v = Table::from_slice(&table).unwrap_or(cfg.ocv_v),
            }
        }
        let ok = cfg.validate().is_ok();
        prop_assert_eq!(Battery::new(cfg).is_ok(), ok);
        let energy = cfg.nominal_energy_wh();
        prop_assert!(energy.is_finite() && energy >= 0.0);
        if !ok {
            prop_assert_eq!(energy, 0.0);
        }
        let mut b = Battery::new(cfg).unwrap_or_else(|_| Battery::new(BatteryConfig::default()).unwrap());
        prop_assert!(b.config().validate().is_ok());
        for &(request, current, dt) in &steps {
            let valid_dt = (1e-6..=3600.0).contains(&dt);
            let max_d = b.max_discharge_terminal_w(dt);
            let max_c = b.max_charge_terminal_w(dt);
            prop_assert!(finite(&[max_d, max_c]) && max_d >= 0.0 && max_c >= 0.0);
            if !valid_dt {
                prop_assert_eq!((max_d, max_c), (0.0, 0.0));
            }
            let s = b.step_power(request, dt);
            prop_assert!(finite(&[s.terminal_w, s.current_a, s.loss_w]), "{s:?}");
            prop_assert_eq!(s.fault, !valid_dt || !request.is_finite());
            let s = b.step_current(current, dt);
            prop_assert!(finite(&[s.terminal_w, s.current_a, s.loss_w]), "{s:?}");
            prop_assert_eq!(s.fault, !valid_dt || !current.is_finite());
            prop_assert!((0.0..=1.0).contains(&b.soc()));
            prop_assert!(finite(&[b.ah_out(), b.cell_ocv_v(probe), b.terminal_voltage_v(probe), b.cell_voltage_v(probe)]));
        }
    }

    /// Fuel cell: Ok exactly when valid; any request and step length give finite
    /// power within the limits, hydrogen within the store, the documented flags.
    #[test]
    fn fuel_cell_is_total(
        e in edits(13),
        steps in prop::collection::vec((f(), prop_oneof![3 => 0.001f64..100.0, 1 => f()]), 1..40),
        probe in f(),
    ) {
        prop_assert!(FuelCellConfig::default().validate().is_ok());
        let mut cfg = FuelCellConfig::default();
        for &(i, v) in &e {
            match i {
                0 => cfg.cells = if v.is_finite() { v.abs().min(2e4) as u32 } else { 0 },
                1 => cfg.open_circuit_cell_v = v,
                2 => cfg.tafel_slope_v = v,
                3 => cfg.exchange_current_a = v,
                4 => cfg.cell_resistance_ohm = v,
                5 => cfg.concentration_m_v = v,
                6 => cfg.concentration_n_per_a = v,
                7 => cfg.max_current_a = v,
                8 => cfg.max_power_w = v,
                9 => cfg.slew_w_per_s = v,
                10 => cfg.hydrogen_capacity_mah = v,
                11 => cfg.initial_power_w = v,
                _ => cfg.converter_efficiency = v,
            }
        }
        let ok = cfg.validate().is_ok();
        prop_assert_eq!(FuelCell::new(cfg).is_ok(), ok);
        let h2 = cfg.hydrogen_capacity_g();
        prop_assert!(h2.is_finite() && h2 >= 0.0 && (ok || h2 == 0.0));
        let mut fc = FuelCell::new(cfg).unwrap_or_else(|_| FuelCell::new(FuelCellConfig::default()).unwrap());
        let c = *fc.config();
        for &(request, dt) in &steps {
            let valid_dt = (1e-6..=3600.0).contains(&dt);
            let max = fc.max_bus_w(dt);
            prop_assert!(max.is_finite() && max >= 0.0 && max <= c.max_power_w);
            let (p, s) = fc.step_bus_power(request, dt);
            prop_assert!(finite(&[p, s.terminal_w, s.current_a, s.loss_w]), "{s:?}");
            prop_assert!(p >= 0.0 && p <= max);
            prop_assert_eq!(s.fault, !valid_dt || !request.is_finite());
            prop_assert!(fc.hydrogen_used_g() <= c.hydrogen_capacity_g());
            prop_assert!((0.0..=1.0).contains(&fc.hydrogen_fraction()));
            let v = fc.stack_voltage_v(probe);
            prop_assert!(v.is_finite() && v >= 0.0 && fc.power_w().is_finite());
        }
    }

    /// Ultracapacitor: Ok exactly when valid; `set_soc` refuses what is not in
    /// [0, 1]; steps stay finite, the voltage within its limits.
    #[test]
    fn ultracapacitor_is_total(
        e in edits(8),
        steps in prop::collection::vec((f(), prop_oneof![3 => 0.001f64..10.0, 1 => f()]), 1..40),
        soc in f(),
    ) {
        prop_assert!(UltracapacitorConfig::default().validate().is_ok());
        let mut cfg = UltracapacitorConfig::default();
        for &(i, v) in &e {
            match i {
                0 => cfg.capacitance_f = v,
                1 => cfg.esr_ohm = v,
                2 => cfg.min_voltage_v = v,
                3 => cfg.max_voltage_v = v,
                4 => cfg.max_power_w = v,
                5 => cfg.max_current_a = v,
                6 => cfg.initial_soc = v,
                _ => cfg.converter_efficiency = v,
            }
        }
        let ok = cfg.validate().is_ok();
        prop_assert_eq!(Ultracapacitor::new(cfg).is_ok(), ok);
        let usable = cfg.usable_energy_j();
        prop_assert!(usable.is_finite() && usable >= 0.0 && (ok || usable == 0.0));
        // What the part delivers at a state: finite, within its rating, 0 when empty
        // or invalid, for any energy (NaN and infinities included).
        for energy in [soc, soc * usable, usable, -1.0, f64::NAN, f64::INFINITY] {
            let w = cfg.deliverable_w_at(energy);
            prop_assert!(w.is_finite() && w >= 0.0 && w <= cfg.max_power_w.max(0.0), "{w}");
            prop_assert!(ok || w == 0.0);
        }
        let mut c = Ultracapacitor::new(cfg).unwrap_or_else(|_| Ultracapacitor::new(UltracapacitorConfig::default()).unwrap());
        let k = *c.config();
        prop_assert_eq!(c.set_soc(soc).is_ok(), (0.0..=1.0).contains(&soc));
        for &(request, dt) in &steps {
            let valid_dt = (1e-6..=3600.0).contains(&dt);
            let (md, mc) = (c.max_discharge_terminal_w(dt), c.max_charge_terminal_w(dt));
            prop_assert!(finite(&[md, mc]) && md >= 0.0 && mc >= 0.0);
            let s = c.step_power(request, dt);
            prop_assert!(finite(&[s.terminal_w, s.current_a, s.loss_w]), "{s:?}");
            prop_assert_eq!(s.fault, !valid_dt || !request.is_finite());
            prop_assert!(c.voltage_v() >= k.min_voltage_v && c.voltage_v() <= k.max_voltage_v * (1.0 + 1e-12));
            prop_assert!((0.0..=1.0).contains(&c.soc()));
            prop_assert!(finite(&[c.energy_j(), c.headroom_j()]) && c.headroom_j() >= 0.0);
        }
    }

    /// Capacitor parts: every name reads back; a module of any cell counts is Ok
    /// exactly with 1..=1000 of each (1 x 1 for "custom") and then valid, with finite
    /// values and a finite mass change; an added mass that is not finite changes
    /// nothing; a field beside its part is accepted only with the part's value.
    #[test]
    fn capacitor_parts_are_total(
        series in prop_oneof![3 => 0u32..5, 1 => any::<u32>(), 1 => 995u32..1005],
        parallel in prop_oneof![3 => 0u32..50, 1 => any::<u32>()],
        dm in f(),
        given in f(),
    ) {
        for part in CapacitorPart::ALL {
            prop_assert_eq!(CapacitorPart::from_name(part.name()), Some(part));
            prop_assert_eq!(part.to_string(), part.name());
            let _ = (part.choices(), part.has_datasheet());
            let counts_ok = (1..=1000).contains(&series) && (1..=1000).contains(&parallel);
            let r = UltracapacitorConfig::from_part(part, series, parallel);
            let expect = match part {
                CapacitorPart::Custom => series == 1 && parallel == 1,
                _ => counts_ok,
            };
            prop_assert_eq!(r.is_ok(), expect, "{:?} {} {}: {:?}", part, series, parallel, r);
            if let Ok(c) = r {
                prop_assert!(c.validate().is_ok());
                prop_assert!(c.mass_change_kg().is_finite());
                prop_assert!(c.usable_energy_j() > 0.0 && c.usable_energy_j().is_finite());
                prop_assert_eq!(c.module().is_some(), part != CapacitorPart::Custom);
            }
            if let Some(cell) = part.cell() {
                let m = cell.module(series, parallel);
                for (_, v) in m.fields() {
                    prop_assert!(v.is_finite() && v > 0.0, "{m:?}");
                }
                prop_assert!(m.mass_kg.is_finite() && m.mass_kg > 0.0);
                let text = PartConflict { field: "esr_ohm", given, part, cells: (series, parallel), value: m.esr_ohm }.to_string();
                prop_assert!(text.contains(part.name()) && text.contains("esr_ohm"));
            }
        }
        prop_assert_eq!(UltracapacitorConfig::from_part(SHIPPED_PART, 1, 1).map(|c| c.mass_change_kg()), Ok(0.0));
        let base = PowerModelConfig::default();
        let moved = base.with_added_mass(dm);
        if dm.is_finite() {
            prop_assert_eq!(moved.validate().is_ok(), AnyPowerModel::new(&moved).is_ok());
        } else {
            prop_assert_eq!(moved, base);
        }
        // The scenario's reading (serde): a field beside a part only with its value.
        #[cfg(feature = "serde")]
        {
            let read = |text: String| serde_json::from_str::<UltracapacitorConfig>(&text);
            let given_json = if given.is_finite() { format!("{given:?}") } else { "1.0".into() };
            let r = read(format!(r#"{{"part": "maxwell-bcap0310", "esr_ohm": {given_json}}}"#));
            let bits = given_json.parse::<f64>().unwrap_or(1.0).to_bits();
            prop_assert_eq!(r.is_ok(), bits == 0.0022f64.to_bits(), "{:?}", r);
            let r = read(format!(r#"{{"esr_ohm": {given_json}}}"#)).unwrap();
            prop_assert_eq!(r.validate().is_ok(), (1e-6..=1e3).contains(&r.esr_ohm));
        }
    }

    /// The bus: Ok exactly when the configuration is valid and the start time
    /// finite; a step is Ok exactly when its time comes after the bus's clock by a
    /// usable length (and, with `step_dt`, matches it), and a refused step changes
    /// nothing; every record and state is finite and flags what the docs say.
    #[test]
    fn bus_is_total_on_the_callers_clock(
        e in edits(4),
        t0 in f(),
        ops in prop::collection::vec((0u8..5, f(), f(), prop_oneof![3 => 0.0f64..700.0, 1 => f()]), 1..40),
        predictive in any::<bool>(),
    ) {
        let mut cfg = PowerSystemConfig::default();
        for &(i, v) in &e {
            match i {
                0 => cfg.fuel_cell.max_power_w = v,
                1 => cfg.battery.max_power_w = v,
                2 => cfg.ultracapacitor.max_power_w = v,
                _ => cfg.battery.initial_soc = v,
            }
        }
        let ok = cfg.validate().is_ok();
        let budget = cfg.budget();
        prop_assert!(finite(&[budget.p_max_w, budget.capacitor_peak_w, budget.bus_peak_w]));
        if !ok {
            prop_assert_eq!(budget.bus_peak_w, 0.0);
            prop_assert!(cfg.validate().unwrap_err().field().is_some());
        }
        prop_assert_eq!(PowerBus::new(&cfg, t0).is_ok(), ok && t0.is_finite());
        let t0 = if t0.is_finite() { t0 } else { 0.0 };
        let Ok(mut bus) = PowerBus::new(&cfg, t0).or_else(|_| PowerBus::new(&PowerSystemConfig::default(), t0)) else {
            return Err(TestCaseError::fail("default bus"));
        };
        prop_assert!(bus.config().validate().is_ok());
        let mut rule = RuleBasedStrategy::new(RuleBasedConfig::default()).unwrap();
        let mut aeps = PredictiveStrategy::new(PredictiveConfig::default()).unwrap();
        for &(kind, a, b, load) in &ops {
            let before = bus.time_s();
            let st = bus.state(a);
            check_state(&st)?;
            prop_assert_eq!(st.t_s(), before);
            let strategy: &mut dyn EnergyStrategy = if predictive { &mut aeps } else { &mut rule };
            let small = 0.001 + (b.abs() % 0.1);
            let (t, dt) = match kind {
                0 => (before + small, None),
                1 => (a, None),
                2 => (before + small, Some(small)),
                3 => (a, Some(b)),
                _ => (before + small, Some(small * 2.0)),
            };
            let r = match dt {
                None => bus.step(t, load, strategy),
                Some(dt) => bus.step_dt(t, dt, load, strategy),
            };
            let elapsed = t - before;
            let clock_ok = t.is_finite() && t > before && (1e-6..=3600.0).contains(&elapsed);
            match r {
                Ok(s) => {
                    prop_assert!(clock_ok, "accepted t = {t} after {before}");
                    check_step(&s, load)?;
                    prop_assert_eq!(bus.time_s(), t);
                    prop_assert_eq!(s.t_s, t);
                    if let Some(dt) = dt {
                        prop_assert_eq!(s.dt_s, dt);
                    }
                }
                Err(err) => {
                    prop_assert_eq!(bus.time_s(), before, "a refused step changed the clock");
                    prop_assert!(!clock_ok || dt.is_some(), "refused {t} after {before}: {err}");
                }
            }
            prop_assert!(finite(&[bus.battery().soc(), bus.capacitor().soc(), bus.fuel_cell().hydrogen_used_g()]));
            prop_assert!(bus.capacitor_mut().energy_j().is_finite());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    /// Profiles are built only from ordered, finite knots and finite estimates; the
    /// strategies give finite allocations and projections for any input.
    #[test]
    fn profiles_and_strategies_are_total(
        ks in knots(),
        est_len_delta in 0usize..3,
        est in estimates(45),
        load in f(),
        lead in f(),
        q in (f(), f()),
        rule_edits in edits(2),
        pred_edits in edits(4),
        st in (0.0f64..1.0, 0u32..20, prop_oneof![3 => Just(0.01), 1 => f()]),
    ) {
        let n = ks.len();
        let est = &est[..(n + est_len_delta / 2).min(est.len()).max(n.min(est.len()))];
        let profile = ProfileView::new(&ks, est);
        let ordered = ks.iter().all(|k| k.t_s.is_finite() && k.t_s.abs() <= 1e12)
            && ks.windows(2).all(|w| w[1].t_s >= w[0].t_s);
        let good_est = est.iter().all(|e| e.mean_w.is_finite() && e.std_w.is_finite()
            && e.mean_w.abs() <= MAX_POWER_W && e.std_w >= 0.0 && e.std_w <= MAX_POWER_W);
        prop_assert_eq!(profile.is_ok(), ordered && good_est && est.len() == n);
        let bus = bus_state(st.0, st.1, st.2);
        check_state(&bus)?;
        let mut rc = RuleBasedConfig::default();
        for &(i, v) in &rule_edits {
            if i == 0 { rc.charge_power_w = v } else { rc.full_soc = v }
        }
        prop_assert_eq!(RuleBasedStrategy::new(rc).is_ok(), rc.validate().is_ok());
        let mut pc = PredictiveConfig::default();
        for &(i, v) in &pred_edits {
            match i {
                0 => pc.reserve_sigma = v,
                1 => pc.reserve_j = v,
                2 => pc.precharge_power_w = Some(v),
                _ => pc.base.full_soc = v,
            }
        }
        prop_assert_eq!(PredictiveStrategy::new(pc).is_ok(), pc.validate().is_ok());
        prop_assert!(RuleBasedConfig::default().validate().is_ok() && PredictiveConfig::default().validate().is_ok());
        let mut rule = RuleBasedStrategy::new(rc).unwrap_or_else(|_| RuleBasedStrategy::new(RuleBasedConfig::default()).unwrap());
        let mut aeps = PredictiveStrategy::new(pc).unwrap_or_else(|_| PredictiveStrategy::new(PredictiveConfig::default()).unwrap());
        prop_assert!(rule.config().validate().is_ok() && aeps.config().validate().is_ok());
        let cap = bus.capacitor_capacity_j();
        let strategies: [&mut dyn EnergyStrategy; 2] = [&mut rule, &mut aeps];
        for s in strategies {
            prop_assert!(!s.name().is_empty());
            let a = s.allocate(load, &bus);
            prop_assert!(finite(&[a.fuel_cell_w, a.battery_w, a.capacitor_w]), "{a:?}");
            if let Ok(p) = &profile {
                s.set_prediction(&bus, p);
                let e1 = s.projected_capacitor_energy_j(&bus, p, lead);
                let e2 = s.projected_without_precharge_j(&bus, p, lead);
                prop_assert!(e1.is_finite() && e2.is_finite());
                let top = cap * (1.0 + 1e-12);
                prop_assert!((0.0..=top).contains(&e1) && (0.0..=top).contains(&e2), "{e1} {e2} of {cap}");
            }
            let r = s.reserve();
            prop_assert!(finite(&[s.precharge_target_j(), r.sigma, r.energy_j]));
        }
        if let Ok(p) = profile {
            prop_assert_eq!(p.len(), n);
            prop_assert_eq!(p.is_empty(), n == 0);
            prop_assert_eq!(p.knots().len(), p.estimates().len());
            let (pm, z) = q;
            let d = p.deficit_energy_j(pm, z);
            prop_assert!(d.is_finite() && d >= 0.0);
            prop_assert!(p.peak_w(z).is_finite() && p.peak_w(z) >= 0.0);
            if let Some(t) = p.first_deficit_time_s(pm, z) {
                prop_assert!(t.is_finite());
            }
            let target = aeps.target_for(&bus, &p);
            prop_assert!(target.is_finite() && (0.0..=cap).contains(&target));
        }
        prop_assert!(aeps.precharge_power_w(&bus).is_finite());
    }

    /// Predictors: `predict` is Ok exactly for parallel slices of valid knots, and
    /// then every estimate and the summary are finite; the feature functions are
    /// finite for any knot.
    #[test]
    fn predictors_are_total(
        ks in knots(),
        extra in 0usize..2,
        err in (f(), f()),
        c in (f(), f(), f(), f()),
        seed in any::<u64>(),
    ) {
        let model = LiuModel::iris_plus(0.9).unwrap();
        let physics = PhysicsPredictor::new(model);
        let stated = PhysicsPredictor::with_error(model, err.0, err.1);
        prop_assert_eq!(stated.is_ok(), (0.0..=10.0).contains(&err.0) && (0.0..=MAX_POWER_W).contains(&err.1));
        let wind = TurbulentWind::new(&WindConfig::default(), seed).unwrap();
        let oracle = OraclePredictor::new(model, wind);
        let oracle_err = OraclePredictor::with_error_of(model, NoWind, &physics);
        let predictors: [&dyn PowerPredictor; 4] = [&physics, &stated.unwrap_or(physics), &oracle, &oracle_err];
        let n = ks.len();
        let valid = ks.iter().all(|k| {
            let f = |v: Vec3, l: f64| v.is_finite() && v.to_array().iter().all(|x| x.abs() <= l);
            k.t_s.is_finite() && k.t_s.abs() <= 1e12 && f(k.position, 1e9) && f(k.velocity, 1e3)
                && f(k.acceleration, 1e4)
        }) && ks.windows(2).all(|w| w[1].t_s >= w[0].t_s);
        for p in predictors {
            prop_assert!(!p.name().is_empty());
            let mut out = vec![PowerEstimate::default(); n + extra];
            let r = p.predict(&ks, &mut out);
            prop_assert_eq!(r.is_ok(), valid && extra == 0, "{:?}", r);
            if let Ok(s) = r {
                prop_assert!(finite(&[s.mean_w, s.peak_w, s.peak_std_w, s.energy_j]), "{s:?}");
                prop_assert!(out.iter().all(|e| e.mean_w.is_finite() && e.std_w.is_finite() && e.std_w >= 0.0));
                let mut raw = vec![PowerEstimate::default(); n];
                prop_assert!(p.estimate(&ks, &mut raw).is_ok());
                prop_assert_eq!(&raw, &out);
            }
        }
        // Any trajectory id maps to a mission whose plans it heads the range of.
        let sample = aeps_core::sample::PowerSample { trajectory_id: seed, ..Default::default() };
        let per = aeps_core::sample::TRAJECTORIES_PER_MISSION;
        prop_assert!(sample.mission_id() * per <= seed && seed - sample.mission_id() * per < per);
        let mut feats = vec![KnotFeatures::default(); n + extra];
        let r = knot_features(&ks, &mut feats);
        prop_assert_eq!(r.is_ok(), valid && extra == 0);
        if r.is_ok() {
            prop_assert!(feats.iter().all(|f| finite(&f.to_array())));
        }
        let tf = trajectory_features(&ks);
        prop_assert!(finite(&[tf.mean_speed_mps, tf.length_m, tf.mean_curvature_per_m]));
        for k in &ks {
            let kc = knot_curvature(k);
            prop_assert!(kc.is_finite() && kc >= 0.0);
        }
        let f = KnotFeatures { speed_mps: c.0, acceleration_mps2: c.1, climb_rate_mps: c.2, curvature_per_m: c.3, trajectory_length_m: c.0, mean_curvature_per_m: c.1 };
        prop_assert!(same_bits(f.to_array()[3], c.3));
        let label = paper_label_w(c.0, c.1, c.2, c.3);
        prop_assert!(label.is_finite());
        if finite(&[c.0, c.1, c.2, c.3]) && [c.0, c.1, c.2, c.3].iter().all(|x| x.abs() < 1e100) {
            prop_assert!(same_bits(label, c.0 + 1e-4 * c.1.abs() + 2e-5 * c.2 * c.3.abs()));
        }
    }

    /// Metrics: every figure finite for any sample, configuration or step record.
    #[test]
    fn metrics_are_total(
        pts in prop::collection::vec((v3_physical(100.0), prop_oneof![3 => 0.0f64..10.0, 1 => f()]), 0..60),
        tri in (v3(), v3(), v3()),
        xs in prop::collection::vec(f(), 0..20),
        cc in (f(), f()),
        ag in (prop::option::of(f()), f(), f()),
        args in (f(), f(), f()),
        step_vals in prop::collection::vec(f(), 7),
        dt in f(),
    ) {
        prop_assert!(ComplexityConfig::default().validate().is_ok() && AgilityConfig::default().validate().is_ok());
        let m = menger_curvature(tri.0, tri.1, tri.2);
        prop_assert!(m.is_finite() && m >= 0.0);
        let mut st = RunningStats::default();
        for &x in &xs {
            st.push(x);
        }
        let kept = xs.iter().filter(|x| x.abs() <= 1e100).count() as u64;
        prop_assert_eq!(st.count, kept);
        prop_assert!(finite(&[st.mean, st.max, st.variance()]) && st.variance() >= 0.0);
        let cfg = ComplexityConfig { sample_spacing_m: cc.0, min_speed_mps: cc.1 };
        prop_assert_eq!(ComplexityAccumulator::new(cfg).is_ok(), cfg.validate().is_ok());
        let mut acc = ComplexityAccumulator::new(cfg).unwrap_or_else(|_| ComplexityAccumulator::new(ComplexityConfig::default()).unwrap());
        for &(p, v) in &pts {
            acc.push(p, v);
        }
        let s = acc.stats();
        prop_assert!(finite(&[s.mean, s.max, s.variance(), acc.length_m()]));
        let agility = AgilityConfig { power_reference_w: ag.0, curvature_reference_per_m: ag.1, safety_reference_m: ag.2 };
        let budget = PowerSystemConfig::default().budget();
        prop_assert!(agility.power_reference(&budget).is_finite());
        prop_assert!(agility.agility(&budget, args.0, args.1, args.2).is_finite());
        let _ = agility.validate();
        let mut power = PowerAccumulator::default();
        let step = BusStep {
            load_w: step_vals[0],
            fuel_cell_w: step_vals[1],
            battery_w: step_vals[2],
            capacitor_w: step_vals[3],
            to_load_w: step_vals[4],
            unmet_w: step_vals[5],
            ..BusStep::default()
        };
        for _ in 0..3 {
            power.push(&step, step_vals[6], dt);
        }
        let books = [power.time_s, power.load_energy_j, power.peak_w, power.unmet_energy_j, power.time_above_p_max_s, power.mean_w()];
        prop_assert!(finite(&books), "{power:?}");
        let mm = MissionMetrics::from_parts(args.2, s, &power, &agility, &budget);
        prop_assert!(finite(&[mm.safety_min_m, mm.curvature_mean_per_m, mm.curvature_var, mm.curvature_max_per_m, mm.power_mean_w, mm.power_peak_w, mm.agility]), "{mm:?}");
        prop_assert!(mm.safety_min_m >= 0.0);
    }

    /// Wind: Ok exactly when valid; any time and place give a finite wind, the mean
    /// where they are not finite.
    #[test]
    fn wind_is_total(e in edits(6), seed in any::<u64>(), t in f(), x in v3(), enabled in any::<bool>()) {
        prop_assert!(WindConfig::default().validate().is_ok());
        let mut cfg = WindConfig { enabled, ..WindConfig::default() };
        for &(i, v) in &e {
            match i {
                0 => cfg.turbulence_sigma_mps = v,
                1 => cfg.length_scale_m = v,
                2 => cfg.reference_speed_mps = v,
                k => cfg.mean_mps[k - 3] = v,
            }
        }
        let ok = cfg.validate().is_ok();
        prop_assert_eq!(TurbulentWind::new(&cfg, seed).is_ok(), ok);
        let w = TurbulentWind::new(&cfg, seed).unwrap_or_else(|_| TurbulentWind::new(&WindConfig::default(), seed).unwrap());
        let u = w.wind_at(t, x);
        prop_assert!(u.is_finite());
        let by_ref: &dyn WindField = &&w;
        prop_assert!(same_v(by_ref.wind_at(t, x), u));
        if !(t.is_finite() && x.is_finite()) {
            prop_assert!(same_v(u, w.wind_at(f64::NAN, Vec3::ZERO)));
        }
        prop_assert_eq!(NoWind.wind_at(t, x), Vec3::ZERO);
    }

    /// The hover check: an error or a finite margin above 1, never a panic.
    #[test]
    fn hover_check_is_total(mass in f(), e in edits(2)) {
        let mut power = PowerSystemConfig::default();
        for &(i, v) in &e {
            if i == 0 { power.fuel_cell.max_power_w = v } else { power.battery.max_power_w = v }
        }
        let model = LiuModel::iris_plus(mass).unwrap_or_else(|_| LiuModel::iris_plus(0.9).unwrap());
        match check_hover_feasible(&model, &power) {
            Ok(m) => {
                prop_assert!(finite(&[m.hover_w, m.p_max_w, m.ratio]) && m.ratio > 1.0);
                prop_assert!(power.validate().is_ok());
            }
            Err(CoreError::CannotHover { hover_w, p_max_w, shortfall_w, .. }) => {
                prop_assert!(finite(&[hover_w, p_max_w, shortfall_w]) && shortfall_w >= 0.0);
            }
            Err(other) => prop_assert!(power.validate().is_err(), "{other}"),
        }
    }
}

// ---------------------------------------------------------------- coverage

/// The public entry points declared in `src/`: `module::function`, `Type::method`,
/// `Trait::method` (declared in a trait) and `Type as Trait` (an impl), read from
/// the rustfmt layout (items at column 0, members at column 4; a file's tests last).
fn public_entry_points() -> Vec<String> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    let mut dirs = vec![root.clone()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).expect("src readable") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    files.sort();
    let fn_name = |l: &str| {
        let i = l.find("fn ").expect("fn") + 3;
        l[i..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect::<String>()
    };
    let strip_generics = |s: &str| {
        let s = s.trim();
        let s = s.strip_prefix("fmt::").unwrap_or(s);
        s.split('<').next().unwrap_or(s).trim().to_string()
    };
    let mut out = Vec::new();
    for f in files {
        let module = f
            .strip_prefix(&root)
            .expect("under src")
            .with_extension("")
            .to_string_lossy()
            .replace('/', "::");
        let text = std::fs::read_to_string(&f).expect("readable");
        let lines: Vec<&str> = text.lines().collect();
        let mut ctx: Option<(bool, String)> = None; // (is_trait_decl, name)
        let mut in_private_mod = false;
        let mut i = 0;
        while i < lines.len() {
            let l = lines[i];
            if l.starts_with("#[cfg(test)]") {
                break;
            }
            if in_private_mod {
                in_private_mod = l != "}";
                i += 1;
                continue;
            }
            if l.starts_with("mod ") && l.ends_with('{') {
                in_private_mod = true;
            } else if l.starts_with("impl") {
                let mut h = l.to_string();
                while !h.trim_end().ends_with('{') {
                    i += 1;
                    h.push(' ');
                    h.push_str(lines[i].trim());
                }
                let mut rest = h.trim_start_matches("impl").trim_end_matches('{').trim();
                if rest.starts_with('<') {
                    let mut depth = 0;
                    let end = rest
                        .char_indices()
                        .find(|&(_, c)| {
                            depth += match c {
                                '<' => 1,
                                '>' => -1,
                                _ => 0,
                            };
                            depth == 0
                        })
                        .map_or(0, |(k, _)| k + 1);
                    rest = rest[end..].trim();
                }
                match rest.split_once(" for ") {
                    Some((tr, ty)) => {
                        out.push(format!("{} as {}", strip_generics(ty), strip_generics(tr)));
                        ctx = None;
                    }
                    None => ctx = Some((false, strip_generics(rest))),
                }
            } else if let Some(t) = l.strip_prefix("pub trait ") {
                ctx = Some((
                    true,
                    strip_generics(t.split([':', ' ']).next().unwrap_or(t)),
                ));
            } else if l == "}" {
                ctx = None;
            } else if l.starts_with("pub fn ") || l.starts_with("pub const fn ") {
                out.push(format!("{module}::{}", fn_name(l)));
            } else if let Some((is_trait, name)) = &ctx {
                let member = if *is_trait {
                    l.starts_with("    fn ")
                } else {
                    l.starts_with("    pub fn ") || l.starts_with("    pub const fn ")
                };
                if member {
                    out.push(format!("{name}::{}", fn_name(l)));
                }
            }
            i += 1;
        }
    }
    out.sort();
    out.dedup();
    out
}

#[test]
fn every_public_entry_point_is_covered() {
    let found = public_entry_points();
    assert!(found.len() > 150, "the scan found only {found:?}");
    let covered: Vec<&str> = COVERED.iter().map(|(e, _)| *e).collect();
    let missing: Vec<&String> = found
        .iter()
        .filter(|e| !covered.contains(&e.as_str()))
        .collect();
    let stale: Vec<&&str> = covered
        .iter()
        .filter(|e| !found.iter().any(|f| f == **e))
        .collect();
    assert!(
        missing.is_empty(),
        "public entry points without a totality property (add them to COVERED and drive them): {missing:?}"
    );
    assert!(
        stale.is_empty(),
        "COVERED names entry points that no longer exist: {stale:?}"
    );
    for (entry, property) in COVERED {
        assert!(
            PROPERTY_CASES.iter().any(|(p, _)| p == property),
            "{entry}: unknown property {property}"
        );
    }
}

/// `cargo test -p aeps-core --test integration totality::coverage_table -- --nocapture` prints
/// every entry point with the property and the number of cases that drive it.
#[test]
fn coverage_table() {
    for (entry, property) in COVERED {
        let cases = PROPERTY_CASES
            .iter()
            .find(|(p, _)| p == property)
            .map_or(0, |(_, c)| *c);
        println!("{entry}\t{property}\t{cases}");
    }
}
