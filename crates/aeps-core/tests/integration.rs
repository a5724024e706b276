//! The integration tests of aeps-core, one module per file beside this one, built as
//! one test binary: one link of the dependencies instead of one per file, so
//! `cargo test --workspace` builds in a fraction of the time (the Speed issue, item
//! 3). Run one file's tests with `cargo test -p aeps-core --test integration NAME::`.
//! `no_alloc_step` is a binary of its own: it counts the allocations of its
//! process, which other tests running beside it would disturb.

mod bus_properties;
mod send_sync;
mod thevenin_pybamm;
mod totality;
