//! Figures of washboard-road runs, drawn with plotters as PNG or SVG.
//!
//! The crate knows nothing of sessions: every figure is built from plain
//! data (slices of positions and heights, per-rotation metrics, grain
//! positions and radii) that the caller, `crates/cli`, reads from a
//! session or a bench CSV. The figures are those of Taberlet, Morris and
//! McElwaine (PRL 2007):
//!
//! - [`figures::profile_and_wheel`]: the bed profile and the wheel's
//!   trajectory over one rotation, airborne stretches marked (Fig. 2);
//! - [`spacetime::SpaceTime`]: bed height or wheel height against position
//!   and rotation, viridis colour map with a colour bar (Fig. 3);
//! - [`figures::ripple_evolution`] and [`figures::drift_against_count`]
//!   (Fig. 4a, 4b);
//! - [`grains::GrainPanels`]: DEM grains as disks coloured by size, packing
//!   fraction or displacement (Fig. 5);
//! - [`figures::bifurcation`] and [`figures::scaling_collapse`] across
//!   sessions;
//! - [`chart::XyChart`]: the generic chart behind all of the above and the
//!   speed-against-accuracy charts of the benches.
//!
//! Text is drawn with DejaVu Sans compiled into the crate (`fonts/`, its
//! licence beside it) through ab_glyph, so labels render the same on a
//! machine with no fonts installed. SVG output names the family
//! `sans-serif` and leaves the glyphs to the viewer.
//!
//! Heights are millimetres on the axes; the data handed in is SI.

pub mod chart;
pub mod colormap;
pub mod figures;
mod font;
pub mod grains;
pub mod spacetime;

use plotters::coord::Shift;
use plotters::prelude::*;

/// An sRGB colour (plotters' type, so callers need not depend on plotters).
pub use plotters::style::RGBColor as Rgb;

/// What can go wrong drawing a figure.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The figure has nothing to draw (names what is missing).
    #[error("nothing to plot: {0}")]
    NoData(String),
    /// The bundled font could not be registered (a corrupt build).
    #[error("the bundled font cannot be loaded")]
    Font,
    /// The drawing backend failed.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Error {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Error::Draw(e.to_string())
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Output format of a figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Png,
    Svg,
}

impl Format {
    /// From a file name's extension (`png` or `svg`, any case).
    pub fn from_extension(path: &std::path::Path) -> Option<Format> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "png" => Some(Format::Png),
            "svg" => Some(Format::Svg),
            _ => None,
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// Something that draws itself onto a drawing area of any backend.
pub trait Figure {
    /// Pixel size the figure is laid out for.
    fn size(&self) -> (u32, u32);
    /// Draws onto `root`, which has [`Figure::size`].
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// Any of the crate's figures, for callers that choose one at run time.
#[derive(Debug, Clone)]
pub enum AnyFigure {
    Chart(chart::XyChart),
    Panels(chart::Panels),
    SpaceTime(spacetime::SpaceTime),
    Grains(grains::GrainPanels),
}

impl Figure for AnyFigure {
    fn size(&self) -> (u32, u32) {
        match self {
            AnyFigure::Chart(f) => f.size(),
            AnyFigure::Panels(f) => f.size(),
            AnyFigure::SpaceTime(f) => f.size(),
            AnyFigure::Grains(f) => f.size(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        match self {
            AnyFigure::Chart(f) => f.draw(root),
            AnyFigure::Panels(f) => f.draw(root),
            AnyFigure::SpaceTime(f) => f.draw(root),
            AnyFigure::Grains(f) => f.draw(root),
        }
    }
}

/// A rendered figure: PNG bytes or SVG text.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub format: Format,
    pub width: u32,
    pub height: u32,
    pub bytes: Vec<u8>,
}

/// Draws a figure into an RGB pixel buffer (row major, 3 bytes a pixel).
pub fn render_rgb<F: Figure>(figure: &F) -> Result<(u32, u32, Vec<u8>)> {
    font::ensure_registered()?;
    let (w, h) = figure.size();
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        figure.draw(&root)?;
        root.present()?;
    }
    Ok((w, h, buf))
}

/// Draws a figure as PNG or SVG.
pub fn render<F: Figure>(figure: &F, format: Format) -> Result<Rendered> {
    font::ensure_registered()?;
    let (width, height) = figure.size();
    let bytes = match format {
        Format::Png => {
            let (w, h, rgb) = render_rgb(figure)?;
            encode_png(w, h, &rgb)?
        }
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
                root.fill(&WHITE)?;
                figure.draw(&root)?;
                root.present()?;
            }
            text.into_bytes()
        }
    };
    Ok(Rendered {
        format,
        width,
        height,
        bytes,
    })
}

fn encode_png(w: u32, h: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| Error::Png(e.to_string()))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| Error::Png(e.to_string()))?;
        writer.finish().map_err(|e| Error::Png(e.to_string()))?;
    }
    Ok(out)
}

/// Decodes an 8-bit RGB or RGBA PNG into RGB pixels, for checks of what
/// was drawn (tests here and in the binary's).
pub fn decode_png(bytes: &[u8]) -> Result<(u32, u32, Vec<u8>)> {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().map_err(|e| Error::Png(e.to_string()))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| Error::Png("image too large".into()))?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| Error::Png(e.to_string()))?;
    let px = match (info.color_type, info.bit_depth) {
        (png::ColorType::Rgb, png::BitDepth::Eight) => 3,
        (png::ColorType::Rgba, png::BitDepth::Eight) => 4,
        other => return Err(Error::Png(format!("unsupported PNG layout {other:?}"))),
    };
    let rgb = buf[..info.buffer_size()]
        .chunks_exact(px)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok((info.width, info.height, rgb))
}

/// Pixel statistics used to check that a figure is not blank and has
/// text where its labels should be.
pub mod check {
    /// Variance of the grey level over the whole image.
    pub fn grey_variance(rgb: &[u8]) -> f64 {
        let n = (rgb.len() / 3).max(1) as f64;
        let grey = |p: &[u8]| (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0;
        let mean = rgb.chunks_exact(3).map(grey).sum::<f64>() / n;
        rgb.chunks_exact(3)
            .map(|p| (grey(p) - mean).powi(2))
            .sum::<f64>()
            / n
    }

    /// Number of dark pixels (all channels below 100) in the rectangle
    /// `[x0, x1) x [y0, y1)` of a `w`-wide RGB image.
    pub fn dark_pixels(rgb: &[u8], w: u32, (x0, y0): (u32, u32), (x1, y1): (u32, u32)) -> usize {
        let h = rgb.len() as u32 / 3 / w.max(1);
        let mut n = 0;
        for y in y0..y1.min(h) {
            for x in x0..x1.min(w) {
                let i = (y as usize * w as usize + x as usize) * 3;
                if rgb[i] < 100 && rgb[i + 1] < 100 && rgb[i + 2] < 100 {
                    n += 1;
                }
            }
        }
        n
    }
}
