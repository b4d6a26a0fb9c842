//! Capabilities asked, not assumed: the formats each output uses are the ones the
//! adapter reports, every output runs on the adapters CI has (Vulkan lavapipe and GL
//! llvmpipe, `WGPU_BACKEND`), and GPU errors are counted, not lost.

use crate::support;

use vplanet::render::caps::{self, Output};
use vplanet::render::gpu::GpuErrorLog;
use vplanet::render::{DomeRenderer, OffscreenTarget, format_for_bit_depth};

/// Every output runs on this adapter, the renderer's HDR format is the one the
/// capabilities choose, and both export bit depths get a target that the device
/// creates and draws into without a GPU error (on GL, `Rgba32Float` is no render
/// target: the 16-bit export falls back to a format that is).
#[test]
fn every_output_runs_and_formats_come_from_the_adapter() {
    let gpu = support::gpu();
    let support = gpu.output_support();
    for s in &support.outputs {
        assert!(
            s.result.is_ok(),
            "{} on {}: {:?}",
            s.output.name(),
            gpu.adapter_summary(),
            s.result
        );
    }
    for output in Output::ALL {
        gpu.require(output).unwrap();
    }
    let features = gpu.device.features();
    let hdr = caps::hdr_format(&gpu.adapter, features).expect("an HDR format");
    let renderer =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    assert_eq!(renderer.hdr_format(), hdr, "{}", gpu.adapter_summary());
    for bits in [8u8, 16] {
        let format = format_for_bit_depth(&gpu.adapter, &gpu.device, bits).unwrap();
        assert!(caps::is_render_target(&gpu.adapter, features, format));
        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let target = OffscreenTarget::new(&gpu.device, [64, 64], format).unwrap();
        let mut r = DomeRenderer::new(&gpu.device, &gpu.queue, format).unwrap();
        r.render(&gpu.device, &gpu.queue, target.view(), [64, 64])
            .unwrap();
        let error = pollster::block_on(scope.pop());
        assert!(error.is_none(), "{bits}-bit {format:?}: {error:?}");
        if bits == 16 {
            assert_eq!(
                target.read_rgba16(&gpu.device, &gpu.queue).unwrap().len(),
                64 * 64 * 4
            );
        }
    }
}

/// An uncaptured GPU error reaches the log (counted, message kept), and the console's
/// banner names it with the dome output's state.
#[test]
fn gpu_errors_are_counted_and_named() {
    let gpu = support::gpu();
    let log = GpuErrorLog::install(&gpu.device);
    assert_eq!(log.count(), 0);
    // A texture of zero width is a validation error.
    vplanet::render::gpu::provoke_validation_error(&gpu.device);
    let _ = gpu.device.poll(wgpu::PollType::wait_indefinitely());
    assert_eq!(log.count(), 1);
    let last = log.last().expect("a message");
    assert!(last.to_lowercase().contains("validation"), "{last}");

    let mut frame = vplanet::ui::FrameStats {
        gpu_errors: log.count(),
        last_gpu_error: log.last(),
        gpu_error_frame: 10,
        frame_index: 10,
        ..Default::default()
    };
    let banner = vplanet::ui::gpu_error_banner(&frame);
    assert!(banner.contains("GPU errors: 1"), "{banner}");
    assert!(banner.contains("FAILING"), "{banner}");
    assert!(banner.contains(&last), "{banner}");
    frame.frame_index = 40;
    let banner = vplanet::ui::gpu_error_banner(&frame);
    assert!(banner.contains("no new error for 30 frames"), "{banner}");
}
