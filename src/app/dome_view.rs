//! The dome image of the live show: the renderer, the texture it draws into once per
//! frame (shown in the dome window and the console preview), and the particle upload,
//! redone only when what is drawn changed ([`UploadKey`]).

use super::AppError;
use super::gpu::{DOME_IMAGE_FORMAT, DomeImage};
use super::playback::{DisplayFrame, DisplayPlayback};
use super::surface::Gpu;
use crate::render::explorer::{Explorer, ExplorerLayout};
use crate::render::output::{OutputKind, OutputStage};
use crate::render::{CaptionSpec, ColorQuantity, DomeRenderer, DomeSettings, ParticleSet, Scene};

/// What the uploaded particles were made of: a new upload is needed when any of it
/// changes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UploadKey {
    /// The run of the colouring keyframe.
    pub generation: u64,
    /// The displayed time the positions were interpolated at.
    pub display_time: f64,
    /// The time of the keyframe that gives the colour quantity.
    pub colour_time: f64,
    /// Particles in that keyframe.
    pub particles: usize,
    /// The colour quantity drawn.
    pub quantity: ColorQuantity,
    /// Whether sprite sizes follow the density.
    pub adaptive_sprites: bool,
    /// Clouds in that keyframe (the explorer's runs; 0: one cloud).
    pub clouds: usize,
}

/// What [`DomeView::render`] did.
#[derive(Clone, Debug, Default)]
pub struct Rendered {
    /// It drew the dome image.
    pub drew: bool,
    /// The dome image was (re)created: its texture changed (register it with egui).
    pub new_image: bool,
    /// Particles drawn, when it uploaded.
    pub uploaded: Option<usize>,
    /// Settings the renderer refused (it kept the last valid ones).
    pub warning: Option<String>,
}

/// The renderer, its image and the upload state.
pub struct DomeView {
    renderer: DomeRenderer,
    output: OutputStage,
    image: Option<DomeImage>,
    uploaded: Option<UploadKey>,
    rendered_settings: Option<DomeSettings>,
    /// The caption last handed to the renderer (outer `None`: never set).
    rendered_caption: Option<Option<CaptionSpec>>,
    rendered_size: [u32; 2],
    positions: DisplayFrame,
    /// Places the explorer's runs on the dome when a state holds several clouds.
    explorer: Explorer,
    /// The renderer holds the explorer's fixed view and captions (set by its upload).
    explorer_shown: bool,
}

impl DomeView {
    /// A renderer with `settings` and the output stage `output` (`--warp`,
    /// `--projection equirect|cubemap`) drawing into the dome image format.
    pub fn new(gpu: &Gpu, settings: DomeSettings, output: &OutputKind) -> Result<Self, AppError> {
        let (mut renderer, output) =
            OutputStage::new(&gpu.device, &gpu.queue, output, DOME_IMAGE_FORMAT)?;
        renderer.set_settings(settings)?;
        // The live show smooths the automatic column-density range in time (about 1 s).
        renderer.set_live_smoothing(Some(crate::render::LiveSmoothing::default()));
        Ok(Self {
            renderer,
            output,
            image: None,
            uploaded: None,
            rendered_settings: None,
            rendered_caption: None,
            rendered_size: [0, 0],
            positions: DisplayFrame::default(),
            explorer: Explorer::new(ExplorerLayout::default()),
            explorer_shown: false,
        })
    }

    /// The dome image (`None` before the first frame).
    pub fn image(&self) -> Option<&DomeImage> {
        self.image.as_ref()
    }

    /// Forces a new upload on the next frame (the particle budget changed).
    pub fn invalidate_upload(&mut self) {
        self.uploaded = None;
    }

    /// Interpolates, uploads and renders into the dome image of `size` when anything
    /// changed: the image size, the settings, the caption (a show's) or the
    /// particles ([`UploadKey`]).
    pub fn render(
        &mut self,
        gpu: &Gpu,
        size: [u32; 2],
        settings: DomeSettings,
        caption: Option<CaptionSpec>,
        playback: &DisplayPlayback,
    ) -> Result<Rendered, AppError> {
        let mut out = Rendered::default();
        if size[0] == 0 || size[1] == 0 {
            return Ok(out);
        }
        if self.image.as_ref().is_none_or(|i| i.size_px != size) {
            self.image = Some(DomeImage::new(
                &gpu.device,
                size,
                super::gpu::has_view_formats(&gpu.adapter),
            ));
            out.new_image = true;
        }
        let settings_changed = self.rendered_settings.as_ref() != Some(&settings);
        if settings_changed {
            if let Err(e) = self.renderer.set_settings(settings.clone()) {
                out.warning = Some(e.to_string());
            }
            self.rendered_settings = Some(settings);
        }
        let exploring = playback
            .colour_keyframe()
            .is_some_and(|k| !k.clouds.is_empty());
        let caption_changed = self.set_caption(&caption, exploring, &mut out);
        let settings_changed = settings_changed || caption_changed;
        let Some(colour) = playback.colour_keyframe() else {
            // Nothing published yet: a black dome.
            if out.new_image {
                self.draw(gpu, size)?;
                out.drew = true;
            }
            return Ok(out);
        };
        let key = UploadKey {
            generation: colour.generation,
            display_time: playback.clock.display_time,
            colour_time: colour.time,
            particles: colour.len(),
            quantity: self.renderer.settings().color_quantity,
            adaptive_sprites: self.renderer.settings().adaptive_sprites,
            clouds: colour.clouds.len(),
        };
        let needs_upload = self.uploaded != Some(key);
        if !(needs_upload || settings_changed || out.new_image || self.rendered_size != size) {
            return Ok(out);
        }
        if needs_upload {
            if !playback.frame(&mut self.positions) {
                return Ok(out);
            }
            let n = self.positions.x.len();
            let fits = |v: &'_ [f32]| (v.len() == n).then_some(());
            let density = fits(&colour.density).map(|()| colour.density.as_slice());
            let quantity = match key.quantity {
                ColorQuantity::Density => density,
                ColorQuantity::Speed => fits(&colour.speed).map(|()| colour.speed.as_slice()),
                ColorQuantity::Fixed => None,
            };
            let particles = ParticleSet {
                x: &self.positions.x,
                y: &self.positions.y,
                z: &self.positions.z,
                quantity,
                density,
                particle_type: (colour.particle_type.len() == n)
                    .then_some(colour.particle_type.as_slice()),
            };
            if colour.clouds.is_empty() {
                self.renderer
                    .set_scene(Scene::from_box_size(colour.box_size));
                self.renderer
                    .upload_particles(&gpu.device, &gpu.queue, &particles)?;
            } else {
                self.explorer.upload(
                    &mut self.renderer,
                    &gpu.device,
                    &gpu.queue,
                    &particles,
                    &colour.clouds,
                    colour.box_size,
                    caption.as_ref(),
                )?;
                self.explorer_shown = true;
            }
            out.uploaded = Some(n);
            self.uploaded = Some(key);
        }
        self.draw(gpu, size)?;
        self.rendered_size = size;
        out.drew = true;
        Ok(out)
    }

    /// Hands the caption to the renderer when it changed, and goes into or out of the
    /// explorer's view (`exploring`: the state holds several clouds; the explorer's
    /// upload then sets the clouds' captions and this one after them). Returns whether
    /// the caption changed.
    fn set_caption(
        &mut self,
        caption: &Option<CaptionSpec>,
        exploring: bool,
        out: &mut Rendered,
    ) -> bool {
        let caption_changed = self.rendered_caption.as_ref() != Some(caption);
        let was_exploring = self.explorer_shown;
        if exploring != was_exploring {
            // Into or out of the explorer: its view and captions go, or come, with
            // the next upload.
            self.uploaded = None;
            if !exploring {
                self.renderer.set_fixed_view(None);
                self.explorer_shown = false;
            }
        }
        if caption_changed && exploring {
            // The explorer's upload sets the clouds' captions and this one after them.
            self.uploaded = None;
            self.rendered_caption = Some(caption.clone());
        } else if caption_changed || (was_exploring && !exploring) {
            // A refused caption (out of range) is said once and not drawn; the show
            // file's captions were checked at load, so this is a hand-made one.
            if let Err(e) = self.renderer.set_caption(caption.as_ref()) {
                out.warning = Some(e.to_string());
                let _ = self.renderer.set_caption(None);
            }
            self.rendered_caption = Some(caption.clone());
        }
        caption_changed
    }

    fn draw(&mut self, gpu: &Gpu, size: [u32; 2]) -> Result<(), AppError> {
        if let Some(image) = &self.image {
            self.output.render(
                &mut self.renderer,
                &gpu.device,
                &gpu.queue,
                &image.view,
                size,
            )?;
        }
        Ok(())
    }
}
