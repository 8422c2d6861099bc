//! The legend's glyphs: printable ASCII rasterised once (DejaVu Sans) into an 8-bit atlas, laid out
//! as pixel-space quads.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use bytemuck::{Pod, Zeroable};

/// DejaVu Sans (its licence is beside it in assets/fonts).
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const ATLAS_W: u32 = 512;
const FIRST: u8 = b' ';
const LAST: u8 = b'~';

/// The legend's font could not be read.
#[derive(Debug, thiserror::Error)]
#[error("the legend's font: {0}")]
pub struct FontError(#[source] ab_glyph::InvalidFont);

/// One overlay vertex: pixel position, atlas coordinate, colour.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct TextVertex {
    pub px: [f32; 2],
    pub uv: [f32; 2],
    pub colour: [f32; 4],
}

#[derive(Debug, Clone, Copy, Default)]
struct Glyph {
    /// Atlas rectangle, pixels.
    x: u32,
    y: u32,
    w: u32,
    h: u32,
    /// Offset of the rectangle from the pen (x) and from the baseline (y), pixels.
    dx: f32,
    dy: f32,
    advance: f32,
}

/// The glyphs of one font size.
pub(crate) struct Atlas {
    pub width: u32,
    pub height: u32,
    /// Coverage, one byte per pixel.
    pub pixels: Vec<u8>,
    glyphs: Vec<Glyph>,
    /// A fully covered pixel (for filled rectangles).
    solid: [f32; 2],
    pub ascent: f32,
    pub line: f32,
}

impl Atlas {
    /// Rasterises the printable ASCII range at `px` pixels.
    pub fn new(px: f32) -> Result<Self, FontError> {
        let font = FontRef::try_from_slice(FONT).map_err(FontError)?;
        let scaled = font.as_scaled(PxScale::from(px));
        let mut glyphs = Vec::new();
        let mut outlines = Vec::new();
        let (mut x, mut y, mut row_h) = (2u32, 2u32, 0u32);
        for c in FIRST..=LAST {
            let id = font.glyph_id(c as char);
            let advance = scaled.h_advance(id);
            let glyph = id.with_scale_and_position(PxScale::from(px), ab_glyph::point(0.0, 0.0));
            let Some(outline) = font.outline_glyph(glyph) else {
                glyphs.push(Glyph { advance, ..Default::default() });
                outlines.push(None);
                continue;
            };
            let b = outline.px_bounds();
            let (w, h) = (b.width().ceil() as u32, b.height().ceil() as u32);
            if x + w + 2 > ATLAS_W {
                (x, y, row_h) = (2, y + row_h + 2, 0);
            }
            glyphs.push(Glyph { x, y, w, h, dx: b.min.x, dy: b.min.y, advance });
            outlines.push(Some(outline));
            x += w + 2;
            row_h = row_h.max(h);
        }
        let height = (y + row_h + 8).next_power_of_two();
        let mut pixels = vec![0u8; (ATLAS_W * height) as usize];
        for (g, o) in glyphs.iter().zip(&outlines) {
            if let Some(o) = o {
                o.draw(|px, py, c| {
                    let (ix, iy) = (g.x + px, g.y + py);
                    if ix < ATLAS_W && iy < height {
                        pixels[(iy * ATLAS_W + ix) as usize] = (c.clamp(0.0, 1.0) * 255.0).round() as u8;
                    }
                });
            }
        }
        // A 4×4 solid block in the bottom-right corner; its centre texel is the "solid" colour.
        for iy in height - 4..height {
            for ix in ATLAS_W - 4..ATLAS_W {
                pixels[(iy * ATLAS_W + ix) as usize] = 255;
            }
        }
        let solid = [(ATLAS_W as f32 - 2.0) / ATLAS_W as f32, (height as f32 - 2.0) / height as f32];
        Ok(Self {
            width: ATLAS_W,
            height,
            pixels,
            glyphs,
            solid,
            ascent: scaled.ascent(),
            line: scaled.height() + scaled.line_gap(),
        })
    }

    fn glyph(&self, c: char) -> Glyph {
        let k = if (FIRST as char..=LAST as char).contains(&c) { c as u8 } else { b'?' };
        self.glyphs[(k - FIRST) as usize]
    }

    /// Width of `s` in pixels.
    pub fn width_of(&self, s: &str) -> f32 {
        s.chars().map(|c| self.glyph(c).advance).sum()
    }

    /// Quads of `s` with its top-left corner at (x, y).
    pub fn text(&self, out: &mut Vec<TextVertex>, x: f32, y: f32, s: &str, colour: [f32; 4]) {
        let baseline = (y + self.ascent).round();
        let mut pen = x.round();
        let (aw, ah) = (self.width as f32, self.height as f32);
        for c in s.chars() {
            let g = self.glyph(c);
            if g.w > 0 {
                let (x0, y0) = (pen + g.dx, baseline + g.dy);
                let (x1, y1) = (x0 + g.w as f32, y0 + g.h as f32);
                let (u0, v0) = (g.x as f32 / aw, g.y as f32 / ah);
                let (u1, v1) = ((g.x + g.w) as f32 / aw, (g.y + g.h) as f32 / ah);
                quad(out, [x0, y0, x1, y1], [u0, v0, u1, v1], colour);
            }
            pen += g.advance;
        }
    }

    /// A filled rectangle [x0, y0, x1, y1].
    pub fn rect(&self, out: &mut Vec<TextVertex>, r: [f32; 4], colour: [f32; 4]) {
        let [u, v] = self.solid;
        quad(out, r, [u, v, u, v], colour);
    }
}

fn quad(out: &mut Vec<TextVertex>, [x0, y0, x1, y1]: [f32; 4], [u0, v0, u1, v1]: [f32; 4], colour: [f32; 4]) {
    let v = |px, py, u, v| TextVertex { px: [px, py], uv: [u, v], colour };
    out.extend([v(x0, y0, u0, v0), v(x1, y0, u1, v0), v(x1, y1, u1, v1)]);
    out.extend([v(x0, y0, u0, v0), v(x1, y1, u1, v1), v(x0, y1, u0, v1)]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_atlas_holds_every_printable_glyph() {
        let a = Atlas::new(18.0).expect("font");
        assert_eq!(a.glyphs.len(), (LAST - FIRST + 1) as usize);
        // Digits share one advance (tabular), so the clock does not jitter.
        let w0 = a.width_of("0");
        assert!((b'1'..=b'9').all(|d| (a.width_of(&(d as char).to_string()) - w0).abs() < 1e-3));
        let g = a.glyph('A');
        let covered = (g.y..g.y + g.h)
            .flat_map(|y| (g.x..g.x + g.w).map(move |x| (x, y)))
            .filter(|&(x, y)| a.pixels[(y * a.width + x) as usize] > 128)
            .count();
        assert!(covered > 20, "'A' is drawn ({covered} pixels)");
        let mut q = Vec::new();
        a.text(&mut q, 0.0, 0.0, "t = 1 s", [1.0; 4]);
        assert_eq!(q.len(), 6 * 4, "four visible glyphs, spaces make no quads");
    }
}
