//! What the plots of `shoal sweep` and `shoal batch` share: the font and the two outputs. Each
//! figure is drawn twice by the same plotters code, once into a pixel buffer (written as PNG with
//! `image`) and once as SVG, so the two files show the same panels.
//!
//! Text is set in DejaVu Sans (`crates/shoal/fonts/DejaVuSans.ttf`, Bitstream Vera licence beside
//! it), compiled into the binary and registered with plotters' `ab_glyph` font table under the
//! generic name `sans-serif`, so no system font library or installed font is needed. The SVG
//! names that family too: a viewer sets its text in its own sans-serif face.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::Context as _;
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// DejaVu Sans 2.37 (Debian's fonts-dejavu-core), unmodified.
static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The family name every text style of the plots uses.
pub const FONT: &str = "sans-serif";

/// Register the embedded font with plotters (once per process; later calls return the first
/// outcome).
pub fn register_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU_SANS).is_ok()
    });
    anyhow::ensure!(
        ok,
        "the embedded font DejaVuSans.ttf could not be read (a broken build of shoal)"
    );
    Ok(())
}

/// A drawn figure: the pixels and the same drawing as SVG text.
#[derive(Debug, Clone)]
pub struct Figure {
    pub png: RgbImage,
    pub svg: String,
}

/// Something that draws itself on a drawing area of any plotters backend.
pub trait Plot {
    /// Draw on `root`, the whole canvas (already white).
    fn draw<DB>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB: DrawingBackend,
        DB::ErrorType: 'static;
}

/// Draw `plot` on a `width`×`height` white canvas, once as pixels and once as SVG.
pub fn figure(plot: &impl Plot, width: u32, height: u32) -> anyhow::Result<Figure> {
    register_font()?;
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        plot.draw(&root)?;
        root.present()?;
    }
    let png = RgbImage::from_raw(width, height, pixels)
        .context("the plot's pixel buffer does not match its size")?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        plot.draw(&root)?;
        root.present()?;
    }
    Ok(Figure { png, svg })
}

impl Figure {
    /// Write `path` (a `.png`) and the SVG beside it (same name, `.svg`); returns the SVG's path.
    pub fn save(&self, path: &Path) -> anyhow::Result<PathBuf> {
        self.png
            .save(path)
            .with_context(|| format!("{}: cannot write the image", path.display()))?;
        let svg_path = path.with_extension("svg");
        std::fs::write(&svg_path, &self.svg)
            .with_context(|| format!("{}: cannot write the image", svg_path.display()))?;
        Ok(svg_path)
    }
}
