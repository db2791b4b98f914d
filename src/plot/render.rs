//! SVG canvases and their PNG (resvg) and PDF (svg2pdf) renderings.

use super::svg::Svg;
use super::*;
use plotters::coord::Shift;
use plotters::prelude::*;

use std::path::PathBuf;

/// Draw with `f` on an SVG canvas ([`Svg`]: plotters' drawings plus sub-pixel curves) of
/// `size` px and return the SVG text; `target` names the file in error messages.
pub fn svg_canvas(
    target: &Path,
    size: (u32, u32),
    f: impl FnOnce(DrawingArea<Svg<'_>, Shift>) -> std::result::Result<(), String>,
) -> Result<String> {
    init_fonts()?;
    let mut svg = String::new();
    {
        let root = Svg::with_string(&mut svg, size).into_drawing_area();
        f(root).map_err(|m| plot_error(target, m))?;
    }
    Ok(svg)
}

/// The usvg tree of an SVG with the committed font as its only font (`sans-serif`).
fn tree(svg: &str, target: &Path) -> Result<resvg::usvg::Tree> {
    let mut opt = resvg::usvg::Options {
        font_family: "DejaVu Sans".into(),
        ..Default::default()
    };
    let db = opt.fontdb_mut();
    db.load_font_data(FONT_DATA.to_vec());
    db.set_sans_serif_family("DejaVu Sans");
    resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| plot_error(target, e))
}

/// PNG bytes of an SVG at `scale` PNG pixels per SVG pixel (antialiased, white where the
/// SVG draws nothing); at [`PNG_SCALE`] it declares 300 dpi.
pub fn png(svg: &str, scale: f32, target: &Path) -> Result<Vec<u8>> {
    use resvg::tiny_skia;
    let tree = tree(svg, target)?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let mut pixmap =
        tiny_skia::Pixmap::new(w, h).ok_or_else(|| plot_error(target, "empty picture"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    // Opaque RGB (the background is white), best compression, 300 dpi declared.
    let rgb: Vec<u8> = pixmap
        .pixels()
        .iter()
        .flat_map(|p| {
            let c = p.demultiply();
            [c.red(), c.green(), c.blue()]
        })
        .collect();
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let dots_per_metre = (300.0 / 0.0254 * scale as f64 / PNG_SCALE as f64).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions {
            xppu: dots_per_metre,
            yppu: dots_per_metre,
            unit: png::Unit::Meter,
        }));
        let mut writer = enc.write_header().map_err(|e| plot_error(target, e))?;
        writer
            .write_image_data(&rgb)
            .map_err(|e| plot_error(target, e))?;
    }
    Ok(out)
}

/// PDF bytes of an SVG (vector, text embedded as a DejaVu subset), [`PDF_DPI`] canvas
/// pixels per inch.
pub fn pdf(svg: &str, target: &Path) -> Result<Vec<u8>> {
    let tree = tree(svg, target)?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions { dpi: PDF_DPI },
    )
    .map_err(|e| plot_error(target, e))
}

/// Write `dir/stem.svg`, `dir/stem.png` (rendered from the SVG at [`PNG_SCALE`]) and
/// `dir/stem.pdf`; returns the three paths.
pub fn write_figure(dir: &Path, stem: &str, svg: &str) -> Result<Vec<PathBuf>> {
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    let pdf_path = dir.join(format!("{stem}.pdf"));
    let png_bytes = png(svg, PNG_SCALE, &png_path)?;
    let pdf_bytes = pdf(svg, &pdf_path)?;
    for (p, bytes) in [
        (&svg_path, svg.as_bytes()),
        (&png_path, &png_bytes[..]),
        (&pdf_path, &pdf_bytes[..]),
    ] {
        std::fs::write(p, bytes).map_err(|e| Error::io(p, e))?;
    }
    Ok(vec![svg_path, png_path, pdf_path])
}
