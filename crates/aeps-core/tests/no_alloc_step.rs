//! One bus + strategy step, a power-motion query and a prediction allocate nothing
//! on the heap (counted with a global counting allocator, on the test's own thread
//! only: the test harness's other threads may allocate meanwhile).

use aeps_core::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Const-initialized and without a destructor, so the allocator may use it.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

// SAFETY: defers to the system allocator and only counts calls.
#[allow(
    unsafe_code,
    reason = "a counting allocator needs to implement GlobalAlloc"
)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_path_does_not_allocate() {
    let model = LiuModel::iris_plus(0.9);
    let mut bus = PowerBus::new(&PowerSystemConfig::default()).unwrap();
    let mut ems = PredictiveStrategy::new(PredictiveConfig::default());
    let predictor = PhysicsPredictor::new(model);
    let knots = [Knot {
        velocity: Vec3::new(5.0, 0.0, 0.0),
        ..Knot::default()
    }; 40];
    let mut out = [PowerEstimate::default(); 40];
    let times: [f64; 40] = core::array::from_fn(|i| i as f64 * 0.1);
    let before = allocs();
    let mut sink = 0.0;
    for k in 0..1000 {
        let load = 80.0 + f64::from(k % 300);
        let st = bus.state(0.01);
        if k % 50 == 0 {
            predictor.predict(&knots, &mut out).unwrap();
            ems.set_prediction(
                &st,
                &aeps_core::ems::ProfileView {
                    t_s: &times,
                    estimates: &out,
                },
            );
        }
        let s = bus.step(load, 0.01, &mut ems);
        let pm = PowerMotion::new(&model);
        sink += s.to_load_w
            + pm.max_acceleration(s.to_load_w, &FlightState::hover(), Vec3::X)
                .unwrap_or(0.0);
    }
    let after = allocs();
    assert!(sink.is_finite());
    assert_eq!(
        after - before,
        0,
        "the step path allocated {} times",
        after - before
    );
}
