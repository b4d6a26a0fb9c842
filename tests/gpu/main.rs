//! The tests that draw with the GPU adapter or open a window: the renderer's golden
//! scenes and projections, the exports, the dome window, the web remote and snapshot
//! playback. `.ci/run` runs this binary on both software adapters (Vulkan lavapipe,
//! then GL llvmpipe); a real GPU must pass it too. One binary rather than one per
//! file: each test binary links wgpu, egui and the rest once, and CI's time went to
//! linking fifty of them.

#[path = "../common/mod.rs"]
mod common;
#[path = "../common/flagship_fixture.rs"]
mod flagship_fixture;
#[path = "../golden/support.rs"]
mod support;

mod app_window;
mod cli_adapters;
mod explore;
mod export_frames;
mod export_outputs;
mod output_cadence;
mod render_caps;
mod render_caption;
mod render_flagship;
mod render_golden;
mod render_look;
mod render_placement;
mod render_projection;
mod render_projection360;
mod render_shaders;
mod render_sprites;
mod render_warp;
mod show_export;
mod snapshot_playback;
mod web_api;
mod web_browser;
