//! The colours: each vehicle's, the obstacles', the reaction shells', the water's and the
//! seabed's for its depth, and the sRGB → linear conversion the shaders are given colours in.

/// Colour of vehicle `i` (sRGB): ten distinct hues, then golden-ratio steps round the wheel.
pub fn vehicle_colour(i: usize) -> [f32; 3] {
    const TEN: [[f32; 3]; 10] = [
        [0.98, 0.75, 0.18],
        [0.95, 0.35, 0.55],
        [0.40, 0.85, 0.35],
        [0.70, 0.50, 0.98],
        [0.99, 0.55, 0.25],
        [0.35, 0.90, 0.90],
        [0.95, 0.95, 0.45],
        [0.85, 0.45, 0.85],
        [0.60, 0.95, 0.65],
        [0.98, 0.65, 0.65],
    ];
    if i < TEN.len() {
        return TEN[i];
    }
    let h = (i as f32 * 0.618_034).fract() * 6.0;
    let (s, v) = (0.65, 0.95);
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [r + v - c, g + v - c, b + v - c]
}

/// Colour of the obstacles' collision spheres (sRGB).
pub const OBSTACLE_COLOUR: [f32; 3] = [0.85, 0.22, 0.16];
/// Colour of the reaction shells (sRGB) and their opacity.
pub(crate) const SHELL_COLOUR: [f32; 3] = [0.95, 0.55, 0.30];
pub(crate) const SHELL_ALPHA: f32 = 0.3;
/// Water: the background and the fog (linear RGB).
pub(crate) const WATER: [f32; 3] = [0.012, 0.06, 0.11];

/// An sRGB colour in linear RGB.
pub(crate) fn linear(c: [f32; 3]) -> [f32; 3] {
    c.map(|v| if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) })
}

/// An sRGB colour in linear RGB, opaque.
pub(crate) fn linear_opaque(c: [f32; 3]) -> [f32; 4] {
    let [r, g, b] = linear(c);
    [r, g, b, 1.0]
}

/// The seabed's colour for its depth (sRGB): sand near the surface to dark blue-grey at 500 m.
pub(crate) fn seabed_colour(depth: f64) -> [f32; 3] {
    let s = ((1.0 + depth.max(0.0)).ln() / (501.0f64).ln()).clamp(0.0, 1.0) as f32;
    let (shallow, deep) = ([0.62, 0.58, 0.42], [0.16, 0.22, 0.30]);
    [0, 1, 2].map(|k| shallow[k] + (deep[k] - shallow[k]) * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicle_colours_are_distinct_and_in_range() {
        let cs: Vec<[f32; 3]> = (0..1000).map(vehicle_colour).collect();
        assert!(cs.iter().flatten().all(|c| (0.0..=1.0).contains(c)));
        for i in 0..10 {
            for j in 0..i {
                let d: f32 = (0..3).map(|k| (cs[i][k] - cs[j][k]).abs()).sum();
                assert!(d > 0.2, "colours {i} and {j} look alike");
            }
        }
    }

    #[test]
    fn deeper_seabeds_are_darker() {
        let lum = |c: [f32; 3]| c[0] + c[1] + c[2];
        assert!(lum(seabed_colour(5.0)) > lum(seabed_colour(50.0)));
        assert!(lum(seabed_colour(50.0)) > lum(seabed_colour(400.0)));
    }
}
