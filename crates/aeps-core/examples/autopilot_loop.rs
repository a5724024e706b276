//! An autopilot-style fixed-rate loop with nothing but aeps-core: every 10 ms the
//! controller asks for an acceleration, the power-motion relation clips it to what
//! the bus can deliver now, the bus serves the power it costs; every 0.5 s the
//! planner's next 4 s are predicted and the predictive strategy pre-charges the
//! capacitor for the hard manoeuvre it sees coming.
//!
//! Run: `cargo run -p aeps-core --example autopilot_loop`

use aeps_core::ems::ProfileView;
use aeps_core::prelude::*;

const DT: f64 = 0.01;
const KNOTS: usize = 40;

fn main() -> Result<(), CoreError> {
    let model = LiuModel::iris_plus(0.9);
    let power = PowerSystemConfig::default();
    check_hover_feasible(&model, &power)?;
    let mut bus = PowerBus::new(&power)?;
    let mut ems = PredictiveStrategy::new(PredictiveConfig::default());
    let predictor = PhysicsPredictor::new(model);
    let pm = PowerMotion::new(&model);

    // The "planner": cruise at 5 m/s, and a hard sideways dodge at t = 20-22 s
    // (12 m/s^2 out, 12 m/s^2 back to zero lateral speed).
    let plan_accel = |t: f64| {
        if (20.0..21.0).contains(&t) {
            Vec3::new(0.0, 12.0, 0.0)
        } else if (21.0..22.0).contains(&t) {
            Vec3::new(0.0, -12.0, 0.0)
        } else {
            Vec3::ZERO
        }
    };
    let mut knots = [Knot::default(); KNOTS];
    let mut times = [0.0; KNOTS];
    let mut est = [PowerEstimate::default(); KNOTS];
    let mut velocity = Vec3::new(5.0, 0.0, 0.0);
    let mut clipped_steps = 0u32;
    for step in 0..3000u32 {
        let t = f64::from(step) * DT;
        if step % 50 == 0 {
            for (i, k) in knots.iter_mut().enumerate() {
                let tk = t + i as f64 * 0.1;
                *k = Knot {
                    t_s: tk,
                    velocity,
                    acceleration: plan_accel(tk),
                    ..Knot::default()
                };
                times[i] = tk;
            }
            predictor.predict(&knots, &mut est)?;
            ems.set_prediction(
                &bus.state(DT),
                &ProfileView {
                    t_s: &times,
                    estimates: &est,
                },
            );
        }
        let state = FlightState {
            velocity,
            ..FlightState::default()
        };
        // What the bus can give right now bounds what the UAV can do.
        let available = bus.state(DT).bus_max_w();
        let (accel, clipped) = pm.clip_acceleration(plan_accel(t), available, &state);
        clipped_steps += u32::from(clipped);
        let load = pm.power_for_acceleration_w(accel, &state);
        let s = bus.step(load, DT, &mut ems);
        velocity += accel * DT;
        if step % 250 == 0 || (2000..2200).contains(&step) && step % 50 == 0 {
            println!(
                "t={t:5.2}s load={:6.1}W fc={:5.1} batt={:6.1} cap={:7.1} cap_soc={:.3} target={:6.0}J",
                s.load_w,
                s.fuel_cell_w,
                s.battery_w,
                s.capacitor_w,
                bus.capacitor().soc(),
                ems.precharge_target_j()
            );
        }
    }
    println!("steps where power, not the plan, bounded the acceleration: {clipped_steps}");
    Ok(())
}
