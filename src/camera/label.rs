//! Per-pixel labels: what each camera pixel shows.

use std::ops::Range;

use crate::observation::Frame;

/// What a pixel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Label {
    /// Sky (or haze beyond the far distance).
    Sky = 0,
    /// The water surface.
    Water = 1,
    /// A bank or the forest floor.
    Ground = 2,
    /// Trees (trunks and canopies) and bushes.
    Vegetation = 3,
    /// A thin overhanging branch.
    Branch = 4,
}

impl Label {
    /// All labels, in code order.
    pub const ALL: [Label; 5] = [
        Label::Sky,
        Label::Water,
        Label::Ground,
        Label::Vegetation,
        Label::Branch,
    ];

    /// The label of a code written by the shaders (unknown codes read as sky).
    pub fn from_code(code: u8) -> Self {
        Self::ALL.get(code as usize).copied().unwrap_or(Label::Sky)
    }

    /// A display colour, for label images.
    pub fn colour(self) -> [u8; 3] {
        match self {
            Label::Sky => [135, 190, 235],
            Label::Water => [20, 60, 200],
            Label::Ground => [140, 100, 50],
            Label::Vegetation => [30, 150, 40],
            Label::Branch => [255, 40, 40],
        }
    }
}

/// One label per pixel, row-major, top row first (the same layout as `Frame`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width × height` labels.
    pub labels: Vec<Label>,
}

impl LabelImage {
    /// The label at column `x`, row `y`.
    pub fn at(&self, x: u32, y: u32) -> Label {
        self.labels[(y * self.width + x) as usize]
    }

    /// Share of pixels with `label` in the region of `columns` × `rows` (clamped to the image).
    pub fn share(&self, label: Label, columns: Range<u32>, rows: Range<u32>) -> f32 {
        let (x0, x1) = (columns.start.min(self.width), columns.end.min(self.width));
        let (y0, y1) = (rows.start.min(self.height), rows.end.min(self.height));
        let total = (x1.saturating_sub(x0) * y1.saturating_sub(y0)) as f32;
        if total == 0.0 {
            return 0.0;
        }
        let hits = (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| self.at(x, y) == label)
            .count();
        hits as f32 / total
    }

    /// Share of all pixels with `label`.
    pub fn share_all(&self, label: Label) -> f32 {
        self.share(label, 0..self.width, 0..self.height)
    }

    /// The labels drawn in their display colours.
    pub fn to_frame(&self) -> Frame {
        Frame {
            width: self.width,
            height: self.height,
            rgb: self.labels.iter().flat_map(|l| l.colour()).collect(),
        }
    }
}
