//! The SVG backend of the figures, with sub-pixel curves.
//!
//! plotters hands a backend whole-pixel coordinates (`BackendCoord` is `(i32, i32)`), so
//! a curve drawn through it is a staircase of whole pixels once rendered (and in the PDF).
//! [`Svg`] writes the same SVG as plotters' `SVGBackend` (plotters-svg 0.3.7, MIT
//! licensed, whose tag writer it follows) for everything plotters draws (axes, ticks,
//! text, bands, legends), and adds elements that carry their own sub-pixel positions:
//! [`FinePath`] (a polyline, solid or dashed) and [`FineDot`] (a filled or open circle).
//! A chart places them with [`PxMap`], the chart's own data-to-pixel map in floating
//! point, so a curve sits where plotters would put it, less the rounding.

use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{
    text_anchor::{HPos, VPos},
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontStyle,
    FontTransform,
};
use std::fmt::Write as _;
use std::ops::Range;

/// A coordinate with at most 2 decimals (1/100 px, below any rendering's resolution),
/// trailing zeros dropped: `95`, `95.5`, `95.25`.
fn num(v: f64) -> String {
    let s = format!("{:.2}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// The `points` attribute of whole-pixel coordinates, as plotters writes it: `x,y ` each.
fn whole_points(path: impl IntoIterator<Item = BackendCoord>) -> String {
    path.into_iter().fold(String::new(), |mut t, (x, y)| {
        let _ = write!(t, "{x},{y} ");
        t
    })
}

fn color(c: BackendColor) -> String {
    let (r, g, b) = c.rgb;
    format!("#{r:02X}{g:02X}{b:02X}")
}

fn escape(buf: &mut String, value: &str) {
    for c in value.chars() {
        match c {
            '<' => buf.push_str("&lt;"),
            '>' => buf.push_str("&gt;"),
            '&' => buf.push_str("&amp;"),
            '"' => buf.push_str("&quot;"),
            '\'' => buf.push_str("&apos;"),
            other => buf.push(other),
        }
    }
}

/// The SVG backend: an SVG document written into a `String`.
pub struct Svg<'a> {
    buf: &'a mut String,
    size: (u32, u32),
    open: Vec<&'static str>,
    saved: bool,
}

impl<'a> Svg<'a> {
    /// A document of `size` px written into `buf`.
    pub fn with_string(buf: &'a mut String, size: (u32, u32)) -> Self {
        let mut s = Svg {
            buf,
            size,
            open: vec![],
            saved: false,
        };
        s.tag(
            "svg",
            &[
                ("width", size.0.to_string()),
                ("height", size.1.to_string()),
                ("viewBox", format!("0 0 {} {}", size.0, size.1)),
                ("xmlns", "http://www.w3.org/2000/svg".into()),
            ],
            false,
        );
        s
    }

    fn tag(&mut self, name: &'static str, attrs: &[(&str, String)], close: bool) {
        self.buf.push('<');
        self.buf.push_str(name);
        for (k, v) in attrs {
            self.buf.push(' ');
            self.buf.push_str(k);
            self.buf.push_str("=\"");
            escape(self.buf, v);
            self.buf.push('"');
        }
        if close {
            self.buf.push_str("/>\n");
        } else {
            self.open.push(name);
            self.buf.push_str(">\n");
        }
    }

    fn close(&mut self) -> bool {
        match self.open.pop() {
            Some(name) => {
                let _ = writeln!(self.buf, "</{name}>");
                true
            }
            None => false,
        }
    }

    /// A polyline through `pts` (px, sub-pixel), `width` px wide, dashed `on`/`off` px
    /// when `dash` is given; joins are round (a dense curve has no miter spikes), ends
    /// are cut square at the end points (a scale bar keeps its length).
    pub fn fine_path(
        &mut self,
        pts: &[(f64, f64)],
        c: BackendColor,
        width: u32,
        dash: Option<(u32, u32)>,
    ) {
        if c.alpha == 0.0 || pts.len() < 2 {
            return;
        }
        let points = pts.iter().fold(String::new(), |mut s, (x, y)| {
            let _ = write!(s, "{},{} ", num(*x), num(*y));
            s
        });
        let mut attrs = vec![
            ("fill", "none".to_string()),
            ("opacity", c.alpha.to_string()),
            ("stroke", color(c)),
            ("stroke-width", width.to_string()),
            ("stroke-linejoin", "round".into()),
        ];
        if let Some((on, off)) = dash {
            attrs.push(("stroke-dasharray", format!("{on} {off}")));
        }
        attrs.push(("points", points.trim_end().to_string()));
        self.tag("polyline", &attrs, true);
    }

    /// A circle of radius `r` px at `at` (px, sub-pixel): filled, or its outline `width`
    /// px wide.
    pub fn fine_circle(&mut self, at: (f64, f64), r: f64, c: BackendColor, fill: bool, width: u32) {
        if c.alpha == 0.0 {
            return;
        }
        let (stroke, fill) = if fill {
            ("none".to_string(), color(c))
        } else {
            (color(c), "none".to_string())
        };
        self.tag(
            "circle",
            &[
                ("cx", num(at.0)),
                ("cy", num(at.1)),
                ("r", num(r)),
                ("opacity", c.alpha.to_string()),
                ("fill", fill),
                ("stroke", stroke),
                ("stroke-width", width.to_string()),
            ],
            true,
        );
    }
}

type Res = Result<(), DrawingErrorKind<std::io::Error>>;

impl DrawingBackend for Svg<'_> {
    type ErrorType = std::io::Error;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Res {
        Ok(())
    }

    fn present(&mut self) -> Res {
        if !self.saved {
            while self.close() {}
            self.saved = true;
        }
        Ok(())
    }

    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Res {
        if c.alpha == 0.0 {
            return Ok(());
        }
        self.tag(
            "rect",
            &[
                ("x", p.0.to_string()),
                ("y", p.1.to_string()),
                ("width", "1".into()),
                ("height", "1".into()),
                ("stroke", "none".into()),
                ("opacity", c.alpha.to_string()),
                ("fill", color(c)),
            ],
            true,
        );
        Ok(())
    }

    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, s: &S) -> Res {
        if s.color().alpha == 0.0 {
            return Ok(());
        }
        self.tag(
            "line",
            &[
                ("opacity", s.color().alpha.to_string()),
                ("stroke", color(s.color())),
                ("stroke-width", s.stroke_width().to_string()),
                ("x1", from.0.to_string()),
                ("y1", from.1.to_string()),
                ("x2", to.0.to_string()),
                ("y2", to.1.to_string()),
            ],
            true,
        );
        Ok(())
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        ul: BackendCoord,
        br: BackendCoord,
        s: &S,
        fill: bool,
    ) -> Res {
        if s.color().alpha == 0.0 {
            return Ok(());
        }
        let (fill, stroke) = if fill {
            (color(s.color()), "none".to_string())
        } else {
            ("none".to_string(), color(s.color()))
        };
        self.tag(
            "rect",
            &[
                ("x", ul.0.to_string()),
                ("y", ul.1.to_string()),
                ("width", (br.0 - ul.0).to_string()),
                ("height", (br.1 - ul.1).to_string()),
                ("opacity", s.color().alpha.to_string()),
                ("fill", fill),
                ("stroke", stroke),
            ],
            true,
        );
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> Res {
        if s.color().alpha == 0.0 {
            return Ok(());
        }
        let points = whole_points(path);
        self.tag(
            "polyline",
            &[
                ("fill", "none".into()),
                ("opacity", s.color().alpha.to_string()),
                ("stroke", color(s.color())),
                ("stroke-width", s.stroke_width().to_string()),
                ("points", points),
            ],
            true,
        );
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> Res {
        if s.color().alpha == 0.0 {
            return Ok(());
        }
        let points = whole_points(path);
        self.tag(
            "polygon",
            &[
                ("opacity", s.color().alpha.to_string()),
                ("fill", color(s.color())),
                ("points", points),
            ],
            true,
        );
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        s: &S,
        fill: bool,
    ) -> Res {
        if s.color().alpha == 0.0 {
            return Ok(());
        }
        let (stroke, fill) = if fill {
            ("none".to_string(), color(s.color()))
        } else {
            (color(s.color()), "none".to_string())
        };
        self.tag(
            "circle",
            &[
                ("cx", center.0.to_string()),
                ("cy", center.1.to_string()),
                ("r", radius.to_string()),
                ("opacity", s.color().alpha.to_string()),
                ("fill", fill),
                ("stroke", stroke),
                ("stroke-width", s.stroke_width().to_string()),
            ],
            true,
        );
        Ok(())
    }

    fn draw_text<S: BackendTextStyle>(&mut self, text: &str, s: &S, pos: BackendCoord) -> Res {
        let c = s.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let (x0, y0) = pos;
        let anchor = match s.anchor().h_pos {
            HPos::Left => "start",
            HPos::Right => "end",
            HPos::Center => "middle",
        };
        let dy = match s.anchor().v_pos {
            VPos::Top => "0.76em",
            VPos::Center => "0.5ex",
            VPos::Bottom => "-0.5ex",
        };
        let mut attrs = vec![
            ("x", x0.to_string()),
            ("y", y0.to_string()),
            ("dy", dy.to_string()),
            ("text-anchor", anchor.to_string()),
            ("font-family", s.family().as_str().to_string()),
            ("font-size", format!("{}", s.size() / 1.24)),
            ("opacity", c.alpha.to_string()),
            ("fill", color(c)),
        ];
        match s.style() {
            FontStyle::Normal => {}
            FontStyle::Bold => attrs.push(("font-weight", "bold".into())),
            other => attrs.push(("font-style", other.as_str().to_string())),
        }
        let degrees = match s.transform() {
            FontTransform::Rotate90 => Some(90),
            FontTransform::Rotate180 => Some(180),
            FontTransform::Rotate270 => Some(270),
            _ => None,
        };
        if let Some(d) = degrees {
            attrs.push(("transform", format!("rotate({d}, {x0}, {y0})")));
        }
        self.tag("text", &attrs, false);
        escape(self.buf, text);
        self.buf.push('\n');
        self.close();
        Ok(())
    }
}

impl Drop for Svg<'_> {
    fn drop(&mut self) {
        let _ = self.present();
    }
}

/// The data-to-pixel map of a chart in floating point: plotters' own map
/// (`Cartesian2d` over the plotting area's pixel range, y upward) without its rounding
/// to whole pixels.
#[derive(Clone, Copy, Debug)]
pub struct PxMap {
    x: Axis,
    y: Axis,
}

#[derive(Clone, Copy, Debug)]
struct Axis {
    lo: f64,
    hi: f64,
    /// Pixel of `lo` and of `hi`.
    px: (f64, f64),
    log: bool,
}

impl Axis {
    fn map(&self, v: f64) -> f64 {
        let f = |v: f64| if self.log { v.ln() } else { v };
        let t = if self.hi == self.lo {
            0.5
        } else {
            (f(v) - f(self.lo)) / (f(self.hi) - f(self.lo))
        };
        self.px.0 + t * (self.px.1 - self.px.0)
    }
}

impl PxMap {
    /// The map of a chart over the data box `x` × `y` whose plotting area covers the
    /// pixels `pixels` (`plotting_area().get_pixel_range()`); `log` marks log-scaled
    /// axes (x, y).
    pub fn new(
        x: (f64, f64),
        y: (f64, f64),
        pixels: (Range<i32>, Range<i32>),
        log: (bool, bool),
    ) -> Self {
        let (px, py) = pixels;
        PxMap {
            x: Axis {
                lo: x.0,
                hi: x.1,
                px: (px.start as f64, (px.end - 1) as f64),
                log: log.0,
            },
            y: Axis {
                lo: y.0,
                hi: y.1,
                px: ((py.end - 1) as f64, py.start as f64),
                log: log.1,
            },
        }
    }

    /// The pixel of the data point `p`.
    pub fn px(&self, p: (f64, f64)) -> (f64, f64) {
        (self.x.map(p.0), self.y.map(p.1))
    }
}

/// A polyline at sub-pixel positions (px), drawn by [`Svg::fine_path`]. It holds no
/// points plotters maps, so it draws on an area of any coordinates.
pub struct FinePath {
    /// Points (px).
    pub pts: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Width (px).
    pub width: u32,
    /// Dash length and gap (px), or solid.
    pub dash: Option<(u32, u32)>,
}

impl FinePath {
    /// The polyline through the data points `pts` of the chart mapped by `map`.
    pub fn on(map: &PxMap, pts: &[(f64, f64)], color: RGBColor, width: u32) -> Self {
        FinePath {
            pts: pts.iter().map(|p| map.px(*p)).collect(),
            color,
            width,
            dash: None,
        }
    }
    /// The same polyline dashed `on`/`off` px.
    pub fn dashed(mut self, (on, off): (u32, u32)) -> Self {
        self.dash = Some((on, off));
        self
    }
}

/// A dot at a sub-pixel position (px), drawn by [`Svg::fine_circle`].
pub struct FineDot {
    /// Centre (px).
    pub at: (f64, f64),
    /// Radius (px).
    pub r: f64,
    /// Colour.
    pub color: RGBColor,
    /// Filled, or an outline `width` px wide.
    pub fill: bool,
    /// Outline width (px).
    pub width: u32,
}

impl FineDot {
    /// A filled dot of radius `r` at the data point `p` of the chart mapped by `map`.
    pub fn on(map: &PxMap, p: (f64, f64), r: u32, color: RGBColor) -> Self {
        FineDot {
            at: map.px(p),
            r: r as f64,
            color,
            fill: true,
            width: 1,
        }
    }
    /// The same dot as an outline `width` px wide.
    pub fn open(mut self, width: u32) -> Self {
        self.fill = false;
        self.width = width;
        self
    }
}

fn backend_color(c: RGBColor) -> BackendColor {
    BackendColor {
        alpha: 1.0,
        rgb: (c.0, c.1, c.2),
    }
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a FinePath {
    type Point = &'a C;
    type IntoIter = std::iter::Empty<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::empty()
    }
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a FineDot {
    type Point = &'a C;
    type IntoIter = std::iter::Empty<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::empty()
    }
}

impl Drawable<Svg<'_>> for FinePath {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        _: I,
        backend: &mut Svg<'_>,
        _: (u32, u32),
    ) -> Res {
        backend.fine_path(&self.pts, backend_color(self.color), self.width, self.dash);
        Ok(())
    }
}

impl Drawable<Svg<'_>> for FineDot {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        _: I,
        backend: &mut Svg<'_>,
        _: (u32, u32),
    ) -> Res {
        backend.fine_circle(
            self.at,
            self.r,
            backend_color(self.color),
            self.fill,
            self.width,
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_two_decimals_and_drop_trailing_zeros() {
        assert_eq!(num(95.0), "95");
        assert_eq!(num(95.5), "95.5");
        assert_eq!(num(95.254), "95.25");
        assert_eq!(num(-0.001), "0");
    }

    /// The float map agrees with plotters' whole-pixel one to within a pixel, and keeps
    /// the fraction plotters drops.
    #[test]
    fn the_float_map_is_plotters_map_without_rounding() {
        let map = PxMap::new((0.0, 10.0), (0.0, 1.0), (100..501, 50..451), (false, false));
        assert_eq!(map.px((0.0, 0.0)), (100.0, 450.0));
        assert_eq!(map.px((10.0, 1.0)), (500.0, 50.0));
        let (x, y) = map.px((0.33, 0.333));
        assert!(
            (x - 113.2).abs() < 1e-9 && (y - 316.8).abs() < 1e-9,
            "{x} {y}"
        );
        let log = PxMap::new((1.0, 100.0), (1.0, 100.0), (0..101, 0..101), (true, true));
        let (x, y) = log.px((10.0, 10.0));
        assert!((x - 50.0).abs() < 1e-9 && (y - 50.0).abs() < 1e-9);
    }
}
