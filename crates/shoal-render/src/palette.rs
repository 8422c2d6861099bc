//! The colours: each vehicle's (shoal-core's palette), the obstacles', the reaction shells', the water's and the
//! seabed's for its depth, and the sRGB → linear conversion the shaders are given colours in.

/// Colour of vehicle `i` of `n` (sRGB, 0–1): shoal-core's palette, the one the figures and the
/// Foxglove scene use (twenty colours, then twenty groups of consecutive vehicles).
pub fn vehicle_colour(i: usize, n: usize) -> [f32; 3] {
    shoal_core::palette::vehicle_rgb_f32(i, n)
}

/// Colour of the obstacles' collision spheres (sRGB).
pub const OBSTACLE_COLOUR: [f32; 3] = [
    shoal_core::palette::OBSTACLE_RGB[0] as f32 / 255.0,
    shoal_core::palette::OBSTACLE_RGB[1] as f32 / 255.0,
    shoal_core::palette::OBSTACLE_RGB[2] as f32 / 255.0,
];
/// A vehicle in a violation, flashing (sRGB): white.
pub(crate) const FLASH_VEHICLE: [f32; 3] = [1.0, 1.0, 1.0];
/// An obstacle in a violation, flashing (sRGB): yellow.
pub(crate) const FLASH_OBSTACLE: [f32; 3] = [1.0, 0.92, 0.2];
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
    fn deeper_seabeds_are_darker() {
        let lum = |c: [f32; 3]| c[0] + c[1] + c[2];
        assert!(lum(seabed_colour(5.0)) > lum(seabed_colour(50.0)));
        assert!(lum(seabed_colour(50.0)) > lum(seabed_colour(400.0)));
    }
}
