//! Contours from segmented mask images: threshold and trace the boundary
//! with sub-pixel accuracy by marching squares (Lorensen & Cline 1987 in
//! 2D), the grey values interpolated linearly along the cell edges.
//!
//! Coordinates are in pixels with the centre of pixel (column `c`, row `r`)
//! at `(c, r)`: x to the right, y down, as in the image.

use std::collections::HashMap;
use std::path::Path;

use sph_boundary::contour::{contains, signed_area, Point};
use sph_core::{Result, SphError};

/// A grey image with values in `[0, 1]`, row-major.
#[derive(Debug, Clone)]
pub struct GreyImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `value[r * width + c]`.
    pub value: Vec<f64>,
}

impl GreyImage {
    /// Decode a PNG (any colour type; converted to 8-bit luminance).
    pub fn from_png_bytes(bytes: &[u8], what: &str) -> Result<Self> {
        let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
            .map_err(|e| SphError::InvalidGeometry(format!("{what}: cannot decode the PNG: {e}")))?;
        let grey = img.to_luma8();
        let (w, h) = grey.dimensions();
        if w < 2 || h < 2 {
            return Err(SphError::InvalidGeometry(format!("{what}: image is {w} x {h} px, too small")));
        }
        Ok(Self {
            width: w as usize,
            height: h as usize,
            value: grey.as_raw().iter().map(|&v| v as f64 / 255.0).collect(),
        })
    }

    /// Read and decode a PNG file.
    pub fn read_png(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| SphError::io(path, e))?;
        Self::from_png_bytes(&bytes, &path.display().to_string())
    }

    /// Value at `(c, r)`, 0 outside the image (so every contour closes).
    fn at(&self, c: i64, r: i64) -> f64 {
        if c < 0 || r < 0 || c >= self.width as i64 || r >= self.height as i64 {
            0.0
        } else {
            self.value[r as usize * self.width + c as usize]
        }
    }
}

/// All closed iso-contours of `img` at `level` (marching squares; saddle
/// cells resolved by the cell-centre average). Each loop is a polygon in
/// pixel coordinates; orientation is not normalised.
pub fn trace(img: &GreyImage, level: f64) -> Vec<Vec<Point>> {
    // edge key: horizontal edge (c, r)-(c+1, r) or vertical (c, r)-(c, r+1)
    let key = |vertical: bool, c: i64, r: i64| -> u64 {
        (((c + 2) as u64) << 33) | (((r + 2) as u64) << 1) | vertical as u64
    };
    let point_on = |vertical: bool, c: i64, r: i64| -> Point {
        let (a, b) =
            if vertical { (img.at(c, r), img.at(c, r + 1)) } else { (img.at(c, r), img.at(c + 1, r)) };
        let f = ((level - a) / (b - a)).clamp(0.0, 1.0);
        if vertical {
            Point::new(c as f64, r as f64 + f)
        } else {
            Point::new(c as f64 + f, r as f64)
        }
    };
    let mut segments: Vec<[u64; 2]> = Vec::new();
    let mut points: HashMap<u64, Point> = HashMap::new();
    for r in -1..img.height as i64 {
        for c in -1..img.width as i64 {
            let v = [img.at(c, r), img.at(c + 1, r), img.at(c + 1, r + 1), img.at(c, r + 1)];
            let inside = v.map(|x| x > level);
            let idx = inside.iter().enumerate().fold(0usize, |s, (k, &b)| s | ((b as usize) << k));
            if idx == 0 || idx == 15 {
                continue;
            }
            // cell edges: 0 top, 1 right, 2 bottom, 3 left
            let edges = [key(false, c, r), key(true, c + 1, r), key(false, c, r + 1), key(true, c, r)];
            let geo = [(false, c, r), (true, c + 1, r), (false, c, r + 1), (true, c, r)];
            let mut add = |a: usize, b: usize| {
                for e in [a, b] {
                    points.entry(edges[e]).or_insert_with(|| point_on(geo[e].0, geo[e].1, geo[e].2));
                }
                segments.push([edges[a], edges[b]]);
            };
            // corner k sits between edges (k + 3) % 4 and k
            if idx == 5 || idx == 10 {
                let centre = v.iter().sum::<f64>() / 4.0 > level;
                for (k, &corner) in inside.iter().enumerate() {
                    if corner != centre {
                        add((k + 3) % 4, k);
                    }
                }
            } else {
                let crossing: Vec<usize> = (0..4).filter(|&e| inside[e] != inside[(e + 1) % 4]).collect();
                add(crossing[0], crossing[1]);
            }
        }
    }
    // link segments into loops through their shared edge points
    let mut by_edge: HashMap<u64, Vec<usize>> = HashMap::new();
    for (s, seg) in segments.iter().enumerate() {
        for &e in seg {
            by_edge.entry(e).or_default().push(s);
        }
    }
    let mut used = vec![false; segments.len()];
    let mut loops = Vec::new();
    for s0 in 0..segments.len() {
        if used[s0] {
            continue;
        }
        used[s0] = true;
        let start = segments[s0][0];
        let mut poly = vec![points[&start]];
        let mut cur = segments[s0][1];
        while cur != start {
            poly.push(points[&cur]);
            let next = by_edge[&cur].iter().copied().find(|&s| !used[s]);
            let Some(s) = next else { break };
            used[s] = true;
            cur = if segments[s][0] == cur { segments[s][1] } else { segments[s][0] };
        }
        if poly.len() >= 3 {
            loops.push(poly);
        }
    }
    loops
}

/// Which edge of a segmented outline to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edge {
    /// The outer boundary of the white region (the largest loop).
    Outer,
    /// The largest loop inside it (the inner edge of an outline band).
    Inner,
}

impl Edge {
    /// From a scene name (`outer`, `inner`).
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "outer" => Ok(Edge::Outer),
            "inner" => Ok(Edge::Inner),
            other => Err(SphError::invalid("geometry.edge", other, "must be \"outer\" or \"inner\"")),
        }
    }
}

/// Threshold `img` at 0.5 and return the chosen boundary: the loop of
/// largest area (outer), or the largest loop inside that one (inner).
/// An image without a white region is an error naming `what`.
pub fn mask_contour(img: &GreyImage, edge: Edge, what: &str) -> Result<Vec<Point>> {
    let mut loops = trace(img, 0.5);
    loops.sort_by(|a, b| signed_area(b).abs().total_cmp(&signed_area(a).abs()));
    let Some(outer) = loops.first() else {
        return Err(SphError::InvalidGeometry(format!(
            "{what}: the mask is empty (no pixel above half intensity), so there is no contour"
        )));
    };
    match edge {
        Edge::Outer => Ok(outer.clone()),
        Edge::Inner => loops[1..].iter().find(|l| contains(outer, l[0])).cloned().ok_or_else(|| {
            SphError::InvalidGeometry(format!(
                "{what}: the outline has no inner edge (a filled region); use \"edge\": \"outer\""
            ))
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_boundary::contour::perimeter;
    use std::f64::consts::PI;

    /// A disc with anti-aliased edges (coverage by 8 x 8 supersampling).
    fn disc(w: usize, h: usize, cx: f64, cy: f64, r: f64) -> GreyImage {
        let mut value = vec![0.0; w * h];
        for row in 0..h {
            for col in 0..w {
                let mut inside = 0;
                for a in 0..8 {
                    for b in 0..8 {
                        let x = col as f64 - 0.5 + (a as f64 + 0.5) / 8.0;
                        let y = row as f64 - 0.5 + (b as f64 + 0.5) / 8.0;
                        if (x - cx).powi(2) + (y - cy).powi(2) < r * r {
                            inside += 1;
                        }
                    }
                }
                value[row * w + col] = inside as f64 / 64.0;
            }
        }
        GreyImage { width: w, height: h, value }
    }

    #[test]
    fn a_disc_is_traced_with_sub_pixel_accuracy() {
        let (cx, cy, r) = (60.3, 55.8, 30.4);
        let img = disc(128, 120, cx, cy, r);
        let c = mask_contour(&img, Edge::Outer, "disc").unwrap();
        let worst = c.iter().map(|p| ((p[0] - cx).hypot(p[1] - cy) - r).abs()).fold(0.0, f64::max);
        assert!(worst < 0.2, "radius off by {worst} px");
        assert!((signed_area(&c).abs() / (PI * r * r) - 1.0).abs() < 2e-3);
        assert!((perimeter(&c) / (2.0 * PI * r) - 1.0).abs() < 1e-2);
    }

    #[test]
    fn an_outline_band_has_an_outer_and_an_inner_edge() {
        let (cx, cy) = (50.0, 50.0);
        let outer = disc(100, 100, cx, cy, 30.0);
        let inner = disc(100, 100, cx, cy, 24.0);
        let band = GreyImage {
            width: 100,
            height: 100,
            value: outer.value.iter().zip(&inner.value).map(|(a, b)| a - b).collect(),
        };
        let o = mask_contour(&band, Edge::Outer, "band").unwrap();
        let i = mask_contour(&band, Edge::Inner, "band").unwrap();
        assert!((signed_area(&o).abs() / (PI * 900.0) - 1.0).abs() < 3e-3);
        assert!((signed_area(&i).abs() / (PI * 576.0) - 1.0).abs() < 3e-3);
        // a filled disc has no inner edge
        assert!(mask_contour(&outer, Edge::Inner, "disc").unwrap_err().to_string().contains("no inner edge"));
    }

    #[test]
    fn an_empty_mask_is_an_error() {
        let img = GreyImage { width: 10, height: 10, value: vec![0.0; 100] };
        let e = mask_contour(&img, Edge::Outer, "frame 2").unwrap_err().to_string();
        assert!(e.contains("frame 2") && e.contains("empty"), "{e}");
        assert!(GreyImage::from_png_bytes(b"not a png", "x.png").is_err());
    }

    #[test]
    fn the_real_frame_matches_its_stated_outline() {
        // data/reference/vfss/frame0_mask.png: outer contour ~18,900 px^2,
        // inner edge ~12,700 px^2 (reference README)
        let img = GreyImage::from_png_bytes(super::super::FRAME0_PNG, "frame0").unwrap();
        assert_eq!((img.width, img.height), (512, 512));
        let o = mask_contour(&img, Edge::Outer, "frame0").unwrap();
        let i = mask_contour(&img, Edge::Inner, "frame0").unwrap();
        let (ao, ai) = (signed_area(&o).abs(), signed_area(&i).abs());
        assert!((ao / 18_900.0 - 1.0).abs() < 0.03, "outer area {ao}");
        assert!((ai / 12_700.0 - 1.0).abs() < 0.03, "inner area {ai}");
        // (its length, 726 px as traced and 672 px once the binary
        // staircase is low-passed, is not comparable with the ~636 points
        // of an 8-connected pixel chain)
        assert!(perimeter(&o) > 636.0);
    }
}
