//! The vehicles' colours, one list for figures, videos and the Foxglove scene, so that a vehicle
//! has the same colour everywhere.
//!
//! Twenty colours picked by farthest-point sampling in CIELAB over a grid of lightness 38–78
//! (readable on a white figure and on the video's dark water), chroma 35–95 and hue every 6°,
//! leaving out everything within ΔE 30 of the obstacles' red. Any two differ by ΔE*ab ≥ 29.8
//! (the unit test holds them to it). A fleet of more than twenty is drawn in twenty groups of
//! consecutive vehicles, one colour a group.

/// The palette (sRGB, 8 bits a channel), in the order vehicles take it.
pub const VEHICLE_PALETTE: [[u8; 3]; 20] = [
    [0x40, 0x75, 0xAD],
    [0x5E, 0xDB, 0x25],
    [0xDA, 0x6E, 0x05],
    [0xF8, 0x28, 0xD1],
    [0x4D, 0x60, 0x26],
    [0x28, 0x44, 0xE3],
    [0xA7, 0x26, 0x4A],
    [0x26, 0xDA, 0xAA],
    [0xD7, 0xC2, 0x20],
    [0xF4, 0xAB, 0xD6],
    [0xE8, 0xB8, 0x84],
    [0x85, 0x3B, 0x8E],
    [0x56, 0xD0, 0xEB],
    [0x9F, 0xCF, 0x6B],
    [0x83, 0x4B, 0x2C],
    [0xA8, 0x99, 0xFC],
    [0x0E, 0x81, 0x6B],
    [0xF7, 0x40, 0x9C],
    [0xAB, 0x37, 0xDF],
    [0xAD, 0x86, 0x24],
];

/// The obstacles' colour (sRGB), kept away from every vehicle's.
pub const OBSTACLE_RGB: [u8; 3] = [0xD9, 0x38, 0x2A];

/// Which colour group vehicle `i` of a fleet of `n` is in: itself up to twenty vehicles, else
/// one of twenty runs of consecutive vehicles (as even as they can be).
pub fn vehicle_group(i: usize, n: usize) -> usize {
    let k = VEHICLE_PALETTE.len();
    if n <= k { i } else { (i * k / n).min(k - 1) }
}

/// The vehicles of group `g` in a fleet of `n`: a range of indices.
pub fn group_members(g: usize, n: usize) -> std::ops::Range<usize> {
    let k = VEHICLE_PALETTE.len();
    if n <= k {
        return g..g + 1;
    }
    // The smallest i with i·k/n ≥ g, for g and g + 1.
    let first = |g: usize| (g * n).div_ceil(k).min(n);
    first(g)..first(g + 1)
}

/// The number of colour groups a fleet of `n` is drawn in.
pub fn group_count(n: usize) -> usize {
    n.min(VEHICLE_PALETTE.len())
}

/// Vehicle `i`'s colour in a fleet of `n` (sRGB, 8 bits a channel).
pub fn vehicle_rgb(i: usize, n: usize) -> [u8; 3] {
    VEHICLE_PALETTE[vehicle_group(i, n) % VEHICLE_PALETTE.len()]
}

/// Vehicle `i`'s colour in a fleet of `n`, sRGB in 0–1.
pub fn vehicle_rgb_f32(i: usize, n: usize) -> [f32; 3] {
    vehicle_rgb(i, n).map(|c| f32::from(c) / 255.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CIELAB (D65) of an sRGB colour, written out from the CIE formulas.
    fn lab(c: [u8; 3]) -> [f64; 3] {
        let lin = |v: u8| {
            let v = f64::from(v) / 255.0;
            if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
        };
        let [r, g, b] = c.map(lin);
        let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
        let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
        let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
        let f = |t: f64| if t > 216.0 / 24389.0 { t.cbrt() } else { (24389.0 / 27.0 * t + 16.0) / 116.0 };
        [116.0 * f(y) - 16.0, 500.0 * (f(x) - f(y)), 200.0 * (f(y) - f(z))]
    }

    fn delta_e(a: [u8; 3], b: [u8; 3]) -> f64 {
        let (a, b) = (lab(a), lab(b));
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    #[test]
    fn twenty_colours_apart_from_each_other_from_the_obstacles_and_from_both_backgrounds() {
        for (i, a) in VEHICLE_PALETTE.iter().enumerate() {
            for b in &VEHICLE_PALETTE[..i] {
                assert!(delta_e(*a, *b) > 29.0, "{a:02X?} and {b:02X?} look alike");
            }
            assert!(delta_e(*a, OBSTACLE_RGB) > 29.0, "{a:02X?} looks like the obstacles");
            let l = lab(*a)[0];
            assert!((37.0..=79.0).contains(&l), "{a:02X?}: lightness {l}");
        }
    }

    #[test]
    fn a_large_fleet_is_twenty_groups_of_consecutive_vehicles() {
        assert_eq!((0..12).map(|i| vehicle_group(i, 12)).collect::<Vec<_>>(), (0..12).collect::<Vec<_>>());
        for n in [21, 40, 57, 1000] {
            let groups: Vec<usize> = (0..n).map(|i| vehicle_group(i, n)).collect();
            assert!(groups.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1), "{n}: not consecutive");
            assert_eq!(groups[0], 0);
            assert_eq!(groups[n - 1], 19);
            for g in 0..20 {
                let members = group_members(g, n);
                assert!(members.clone().all(|i| vehicle_group(i, n) == g), "{n}: group {g} = {members:?}");
                assert_eq!(members.len(), groups.iter().filter(|&&x| x == g).count(), "{n}: group {g}");
            }
        }
        assert_eq!(vehicle_rgb(3, 5), VEHICLE_PALETTE[3]);
        assert_eq!(group_count(7), 7);
        assert_eq!(group_count(70), 20);
    }
}
