//! One palette for everything a person looks at: the 3-D scene of the MCAP log, the SVG plots
//! and the series of the viewer layout (`validation/foxglove-layout.json`).
//!
//! Each plant's hue is keyed by its kind ([`color`]: Paul Tol's "vibrant" cyan, orange,
//! magenta and teal, which stay apart for the common colour-vision deficiencies); this module
//! also says how opaque each plant is drawn in the scene, and the neutral colours of the
//! desired pose and of the text. A test checks that the layout's series colours are these, so
//! the viewer and the plots cannot drift apart. Colours are presentation: the plant layer
//! knows none.

use crate::plant::{PlantKind, Role};

/// An RGB colour, components in \[0, 1\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgb {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
}

impl Rgb {
    /// The colour of 8-bit components `r, g, b` (`Rgb::bytes(0x33, 0xbb, 0xee)` is `#33bbee`).
    pub const fn bytes(r: u8, g: u8, b: u8) -> Rgb {
        Rgb {
            r: r as f32 / 255.0,
            g: g as f32 / 255.0,
            b: b as f32 / 255.0,
        }
    }

    /// The 8-bit components, rounded.
    pub fn to_bytes(self) -> [u8; 3] {
        let u = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
        [u(self.r), u(self.g), u(self.b)]
    }

    /// `#rrggbb`, lower case: the form the viewer layout and the SVG plots use.
    pub fn hex(self) -> String {
        let [r, g, b] = self.to_bytes();
        format!("#{r:02x}{g:02x}{b:02x}")
    }
}

/// Each plant's colour, keyed by its kind (the kind statics themselves, compared by identity,
/// not by name): Paul Tol's "vibrant" colours. They stay apart for the common colour-vision
/// deficiencies, and the first three share one lightness (57%), so that a viewer which darkens
/// a series (Foxglove 1.48 draws plot points 30% darker) still shows the hue. A plant added to
/// the registry gets its row here; one that has none is drawn in [`UNKNOWN`].
static COLORS: &[(&PlantKind, Rgb)] = &[
    // Tol "vibrant" cyan.
    (
        &crate::plant::analytic::ANALYTIC,
        Rgb::bytes(0x33, 0xbb, 0xee),
    ),
    // Tol "vibrant" orange.
    (
        &crate::plant::rapier::MULTIBODY,
        Rgb::bytes(0xee, 0x77, 0x33),
    ),
    // Tol "vibrant" magenta.
    (&crate::plant::rapier::IMPULSE, Rgb::bytes(0xee, 0x33, 0x77)),
    // Tol "vibrant" teal.
    #[cfg(feature = "mujoco")]
    (&crate::plant::mujoco::MUJOCO, Rgb::bytes(0x00, 0x99, 0x88)),
];

/// The colour of a plant `COLORS` has no row for: Tol's grey.
pub const UNKNOWN: Rgb = Rgb::bytes(0xbb, 0xbb, 0xbb);

/// A plant's colour wherever it is drawn: the 3-D scene, the SVG plots and the series of
/// `validation/foxglove-layout.json` (its row of `COLORS`).
pub fn color(kind: &PlantKind) -> Rgb {
    COLORS
        .iter()
        .find(|(k, _)| std::ptr::eq(*k, kind))
        .map_or(UNKNOWN, |(_, c)| *c)
}

/// A colour with opacity, components in \[0, 1\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rgba {
    /// The colour.
    pub rgb: Rgb,
    /// Opacity: 1 opaque, 0 invisible.
    pub a: f64,
}

/// The desired course (the SVG plots' "desired" curves): a neutral dark grey.
pub const DESIRED: Rgb = Rgb::bytes(0x4d, 0x4d, 0x4d);

/// Fill of the desired-pose ghost in the scene: Tol's "bright" yellow, a hue no plant has,
/// translucent, so the object shows through it and the desired pose stands out from every
/// copy.
pub const GHOST_FILL: Rgba = Rgba {
    rgb: Rgb::bytes(0xcc, 0xbb, 0x44),
    a: 0.6,
};

/// Edges of the desired-pose ghost (line primitives along every box edge): black, opaque,
/// drawn thicker than the copies' edges.
pub const GHOST_EDGE: Rgba = Rgba {
    rgb: Rgb::bytes(0x00, 0x00, 0x00),
    a: 1.0,
};

/// Opacity of an engine's copy drawn overlaid on the reference (`run --overlay`): a
/// translucent shell, so the reference and every other copy show through it.
pub const OVERLAY_ALPHA: f64 = 0.3;

/// Text of the scene's labels when a plant's own colour would be too light to read.
pub const TEXT: Rgb = Rgb::bytes(0x1a, 0x1a, 0x1a);

/// How a plant's bodies are drawn in the scene: its [`color`], the reference opaque and
/// the engine models slightly translucent (they are drawn beside it, see the display offsets
/// of `output::mcap::write`, and the translucency says "a copy, drawn for comparison").
pub fn scene_fill(kind: &PlantKind) -> Rgba {
    Rgba {
        rgb: color(kind),
        a: match kind.role {
            Role::Reference => 1.0,
            Role::Engine => 0.8,
        },
    }
}

/// `#rrggbb` of a colour (the layout's and the SVGs' form).
pub fn hex(c: Rgb) -> String {
    c.hex()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::registry::PLANTS;

    /// Every plant of the registry has its own row, and no two plants share a colour (the
    /// plots and the scene tell the plants apart by colour alone).
    #[test]
    fn every_registered_plant_has_its_own_colour() {
        let colours: Vec<Rgb> = PLANTS.iter().map(|k| color(k)).collect();
        for (k, c) in PLANTS.iter().zip(&colours) {
            assert_ne!(*c, UNKNOWN, "{}: no row in COLORS", k.name);
        }
        for i in 0..colours.len() {
            for j in 0..i {
                assert_ne!(
                    colours[i], colours[j],
                    "{} and {}",
                    PLANTS[i].name, PLANTS[j].name
                );
            }
        }
    }
}
