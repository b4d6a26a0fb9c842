//! The tests that run once: the physics (the collapse, the waves, conservation, the
//! Poisson solver, nested grids), the inputs' checks (presets, shows, OSC, snapshots,
//! fuzzing), the console, the live show's soak and clean exits. Some of these start
//! `vplanet show` under xvfb on the default adapter; the GPU tests proper, run on both
//! backends, are in `tests/gpu`. One binary rather than one per file: CI's time went
//! to linking fifty of them.

#[path = "../common/mod.rs"]
mod common;

mod app_exchange;
mod app_settings;
mod app_sim_panic;
mod app_snapshot_playback;
mod bench_json;
mod block_kernels;
mod chase;
mod clean_exit;
mod config;
mod conservation;
mod cross_check;
mod explorer_player;
mod flux_order;
mod fuzz_inputs;
mod ideal_bits;
mod ideal_gas;
mod isolated;
mod live_soak;
mod nested;
mod osc;
mod osc_show;
mod physics;
mod poisson;
mod render_uniforms;
mod reproduce_modes;
mod restart_untrusted;
mod show_live;
mod snapshot_h5py;
mod snapshot_ics;
mod snapshot_restart;
mod ui_console;
mod ui_explorer;
mod ui_show;
