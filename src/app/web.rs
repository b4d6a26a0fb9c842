//! `vplanet show --web`: once per frame the window drains the web remote's bounded
//! channel into the console's intents ([`Console::apply_remote`], as OSC does), answers
//! each request with the console's verdict, publishes the status the pages show, and
//! while anyone watches reads the dome image back for the preview (at most once a
//! second, without waiting: the copy is mapped on a later frame). `docs/web.md`.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::{Duration, Instant};

use super::gpu::DomeImage;
use super::surface::Gpu;
use crate::ui::{Console, WebPanel, WindowState};
use crate::web::{PREVIEW_PERIOD_MS, PreviewFrame, WebAccess, WebLink};

/// `--web [ADDR:]PORT` with its access (checked by the command line).
#[derive(Clone, Debug)]
pub struct WebOptions {
    /// Where to listen.
    pub address: std::net::SocketAddr,
    /// The token, if one is needed.
    pub access: WebAccess,
}

/// The show's web remote: the link and the preview's read-back.
pub struct WebHook {
    link: WebLink,
    readback: Readback,
    /// The page's address as the console shows it (with the token).
    url: String,
}

/// Starts the server and logs where (stderr): the address, and the page's address
/// with its token; a non-loopback address says that it is reachable from the network.
pub fn start(options: &WebOptions) -> Result<WebHook, crate::web::WebError> {
    let link = WebLink::start(options.address, options.access.clone())?;
    let bound = link.local_addr();
    let url = match link.token() {
        Some(t) => format!("http://{bound}/?token={t}"),
        None => format!("http://{bound}/"),
    };
    if bound.ip().is_loopback() {
        eprintln!("vplanet show: web remote listening on {bound}: {url}");
    } else {
        eprintln!(
            "vplanet show: web remote listening on {bound} (not loopback: reachable from the \
             network, as asked by --web; every request needs the token): {url}"
        );
    }
    Ok(WebHook {
        link,
        readback: Readback::default(),
        url,
    })
}

impl WebHook {
    /// Carries out the requests received since the last frame, answers them, then
    /// publishes the status (`display_time`: the simulation time on the dome) and hands
    /// the console the counts.
    pub fn apply(&mut self, console: &mut Console, display_time: f64, window: &mut WindowState) {
        for request in self.link.drain() {
            let verdict = console.apply_remote(request.command.clone());
            self.link.finish(request, verdict);
        }
        let fps = super::remote::fps(window);
        self.link.publish(console.web_status(display_time, fps));
        window.web = Some(WebPanel {
            address: self.link.local_addr().to_string(),
            url: self.url.clone(),
            clients: self.link.clients(),
            counts: self.link.counts(),
        });
    }

    /// The preview: maps a copy made on an earlier frame and hands it to the encoder,
    /// or starts a new copy of `image` when one is due and anyone watches.
    pub fn preview(&mut self, gpu: &Gpu, image: &DomeImage) {
        if let Some(frame) = self.readback.collect(gpu) {
            self.link.offer_preview(frame);
        }
        let due = self
            .readback
            .started
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(PREVIEW_PERIOD_MS));
        if due && self.readback.pending.is_none() && self.link.preview_wanted() {
            self.readback.start(gpu, image);
        }
    }
}

/// The map's state, set by wgpu's callback.
const MAPPING: u8 = 0;
const MAPPED: u8 = 1;
const FAILED: u8 = 2;

/// A copy of the dome image on its way to the CPU.
struct Pending {
    buffer: wgpu::Buffer,
    state: Arc<AtomicU8>,
    size_px: [u32; 2],
    padded_row: u32,
}

/// The preview's read-back: at most one copy in flight.
#[derive(Default)]
struct Readback {
    pending: Option<Pending>,
    started: Option<Instant>,
}

impl Readback {
    /// Copies `image` into a mappable buffer and asks for the map (never waits).
    fn start(&mut self, gpu: &Gpu, image: &DomeImage) {
        let [w, h] = image.size_px;
        // The dome image is RGBA8 (`DOME_IMAGE_FORMAT`): 4 bytes a pixel.
        let padded_row = (w * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("web preview readback"),
            size: u64::from(padded_row) * u64::from(h),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("web preview readback"),
            });
        encoder.copy_texture_to_buffer(
            image.texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        gpu.queue.submit([encoder.finish()]);
        let state = Arc::new(AtomicU8::new(MAPPING));
        let set = state.clone();
        buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            set.store(if r.is_ok() { MAPPED } else { FAILED }, Ordering::Release);
        });
        self.pending = Some(Pending {
            buffer,
            state,
            size_px: [w, h],
            padded_row,
        });
        self.started = Some(Instant::now());
    }

    /// The pixels of the copy in flight once it is mapped (polls the device without
    /// waiting).
    fn collect(&mut self, gpu: &Gpu) -> Option<PreviewFrame> {
        let p = self.pending.as_ref()?;
        if p.state.load(Ordering::Acquire) == MAPPING {
            let _ = gpu.device.poll(wgpu::PollType::Poll);
        }
        match p.state.load(Ordering::Acquire) {
            MAPPING => return None,
            FAILED => {
                self.pending = None;
                return None;
            }
            _ => {}
        }
        let p = self.pending.take()?;
        let [w, h] = p.size_px;
        let row = (w * 4) as usize;
        let mut rgba = Vec::with_capacity(row * h as usize);
        {
            let mapped = p.buffer.get_mapped_range(..).ok()?;
            for chunk in mapped.chunks_exact(p.padded_row as usize) {
                rgba.extend_from_slice(&chunk[..row]);
            }
        }
        p.buffer.unmap();
        Some(PreviewFrame {
            rgba,
            size_px: p.size_px,
        })
    }
}
