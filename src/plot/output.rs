//! One drawing, three formats. plotters draws every figure once, as SVG (text stays text);
//! resvg rasterises that SVG to PNG at the asked resolution and svg2pdf turns it into a vector
//! PDF, both with the embedded DejaVu Sans, so a figure looks the same in every format and on
//! every machine.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use svg2pdf::usvg;

use super::{FONT, PlotError};

/// A figure format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Format {
    /// SVG, as plotters draws it.
    Svg,
    /// PNG, rasterised at the options' dpi.
    Png,
    /// PDF, vector (one page the figure's size).
    Pdf,
}

impl Format {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
            Format::Pdf => "pdf",
        }
    }

    /// The format of extension `ext` (case-insensitive).
    pub fn from_extension(ext: &str) -> Option<Self> {
        match ext.to_ascii_lowercase().as_str() {
            "svg" => Some(Format::Svg),
            "png" => Some(Format::Png),
            "pdf" => Some(Format::Pdf),
            _ => None,
        }
    }
}

/// How figures are written: which formats, at what size and resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The formats, each figure in every one (default SVG and PNG).
    pub formats: Vec<Format>,
    /// Every figure's size in CSS pixels (1/96 in), instead of each figure's own.
    pub size: Option<(u32, u32)>,
    /// The PNGs' resolution, dots per inch: a figure W px wide is W · dpi / 96 pixels wide as
    /// PNG (default 96: one pixel per CSS pixel). SVG and PDF are vector and keep their size.
    pub dpi: f32,
}

impl Default for Options {
    fn default() -> Self {
        Self { formats: vec![Format::Svg, Format::Png], size: None, dpi: 96.0 }
    }
}

/// The largest figure, CSS pixels a side, and the largest PNG, pixels a side.
pub const MAX_SIDE_PX: u32 = 10_000;
/// The largest PNG side, pixels.
pub const MAX_PNG_SIDE: u32 = 20_000;

/// `svg,png,pdf` → the formats, or why not.
pub fn parse_formats(s: &str) -> Result<Vec<Format>, String> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim) {
        let f = Format::from_extension(part)
            .ok_or_else(|| format!("{part:?} is not a figure format (svg, png or pdf, comma-separated)"))?;
        if !out.contains(&f) {
            out.push(f);
        }
    }
    if out.is_empty() {
        return Err("no format given".into());
    }
    out.sort();
    Ok(out)
}

/// `1200x800` → (1200, 800), or why not.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{s:?} is not WIDTHxHEIGHT in pixels (e.g. 1200x800), each 100–{MAX_SIDE_PX}");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if !(100..=MAX_SIDE_PX).contains(&w) || !(100..=MAX_SIDE_PX).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// The fonts the SVG's text is laid out with: DejaVu Sans as every generic family.
fn usvg_options() -> &'static usvg::Options<'static> {
    static OPTIONS: OnceLock<usvg::Options<'static>> = OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(FONT.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        db.set_serif_family("DejaVu Sans");
        db.set_monospace_family("DejaVu Sans");
        usvg::Options { fontdb: Arc::new(db), font_family: "DejaVu Sans".into(), ..Default::default() }
    })
}

/// Writes the SVG document `svg` as `stem`.svg / .png / .pdf, as `opts` asks; returns the paths.
pub(crate) fn write(stem: &Path, svg: &str, opts: &Options) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();
    let mut tree = None;
    for f in &opts.formats {
        let path = stem.with_extension(f.extension());
        let bytes = match f {
            Format::Svg => svg.as_bytes().to_vec(),
            Format::Png | Format::Pdf => {
                if tree.is_none() {
                    tree = Some(usvg::Tree::from_str(svg, usvg_options()).map_err(|e| PlotError::Draw(Box::new(e)))?);
                }
                let Some(tree) = tree.as_ref() else { unreachable!("parsed above") };
                if *f == Format::Png { png(tree, opts.dpi)? } else { pdf(tree)? }
            }
        };
        std::fs::write(&path, bytes).map_err(|source| PlotError::Write { path: path.clone(), source })?;
        written.push(path);
    }
    Ok(written)
}

/// The tree rasterised at `dpi` (96 = its own size), as PNG bytes.
fn png(tree: &usvg::Tree, dpi: f32) -> Result<Vec<u8>, PlotError> {
    let scale = dpi / 96.0;
    let size = tree.size();
    let (w, h) = ((size.width() * scale).ceil() as u32, (size.height() * scale).ceil() as u32);
    if w > MAX_PNG_SIDE || h > MAX_PNG_SIDE {
        return Err(PlotError::TooLarge { w, h });
    }
    let mut pixmap = resvg::tiny_skia::Pixmap::new(w.max(1), h.max(1)).ok_or(PlotError::TooLarge { w, h })?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(tree, resvg::tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| PlotError::Draw(Box::new(e)))
}

/// The tree as a one-page vector PDF (1 CSS pixel = 0.75 pt).
fn pdf(tree: &usvg::Tree) -> Result<Vec<u8>, PlotError> {
    let page = svg2pdf::PageOptions { dpi: 96.0 };
    svg2pdf::to_pdf(tree, svg2pdf::ConversionOptions::default(), page)
        .map_err(|e| PlotError::Draw(format!("PDF: {e}").into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_and_sizes_parse_or_say_why_not() {
        assert_eq!(parse_formats("pdf,svg,png,svg"), Ok(vec![Format::Svg, Format::Png, Format::Pdf]));
        assert_eq!(parse_formats(" PNG "), Ok(vec![Format::Png]));
        assert!(parse_formats("svg,jpeg").unwrap_err().contains("\"jpeg\""));
        assert_eq!(parse_size("1200x800"), Ok((1200, 800)));
        for bad in ["1200", "12x800", "axb", "1200x800x3", "20000x800", ""] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn an_svg_becomes_a_png_at_the_asked_dpi_and_a_pdf_with_its_text() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="200" height="100">
            <rect x="0" y="0" width="100" height="100" fill="rgb(255,0,0)"/>
            <text x="120" y="50" font-family="sans-serif" font-size="20">auv1</text></svg>"#;
        let dir = std::env::temp_dir().join(format!("shoal-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let opts = Options { formats: vec![Format::Svg, Format::Png, Format::Pdf], size: None, dpi: 192.0 };
        let files = write(&dir.join("f"), svg, &opts).expect("written");
        assert_eq!(files.len(), 3);
        let png = std::fs::read(dir.join("f.png")).expect("png");
        let decoder = png::Decoder::new(std::io::Cursor::new(png));
        let mut reader = decoder.read_info().expect("a PNG");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("a frame");
        // Twice the size at 192 dpi; the left half red, the text drawn (dark pixels) on the right.
        assert_eq!((info.width, info.height), (400, 200));
        let px = |x: usize, y: usize| &buf[(y * info.width as usize + x) * 4..][..3];
        assert_eq!(px(100, 100), &[255, 0, 0]);
        let dark = (240..400).flat_map(|x| (0..200).map(move |y| (x, y))).filter(|&(x, y)| px(x, y)[0] < 100).count();
        assert!(dark > 200, "the text is not drawn: {dark} dark pixels");
        let pdf = std::fs::read(dir.join("f.pdf")).expect("pdf");
        assert!(pdf.starts_with(b"%PDF-"));
        // 200 × 100 CSS px is 150 × 75 pt; the font is embedded.
        let text = String::from_utf8_lossy(&pdf);
        assert!(text.contains("/MediaBox [0 0 150 75]"), "{}", &text[..text.len().min(2000)]);
        assert!(text.contains("FontFile2") || text.contains("FontFile3"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
