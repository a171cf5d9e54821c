//! The small map: the top-down view, the path so far coloured by who flew, failures, and
//! the UAV with its heading.

use rerun::external::egui::{self, Color32, Pos2, Rect, Stroke, TextureHandle, Vec2};

use crate::pilot::Control;

/// Blue for the agent, orange for the person (as in recordings).
pub const AGENT: Color32 = Color32::from_rgb(40, 110, 200);
/// The person's colour.
pub const PERSON: Color32 = Color32::from_rgb(240, 150, 30);

/// What the map shows.
pub struct Track<'a> {
    /// The top-down view.
    pub texture: &'a TextureHandle,
    /// The world's extent, m: (west, south), (east, north).
    pub bounds: ([f32; 2], [f32; 2]),
    /// Positions flown (world x, y, m) and who flew each.
    pub path: &'a [([f32; 2], Control)],
    /// Where failures happened.
    pub failures: &'a [[f32; 2]],
    /// The UAV's heading now, degrees.
    pub heading_deg: f32,
    /// A recorded flight's path (grey), and the point on it to re-fly from.
    pub recorded: Option<(&'a [[f32; 2]], usize)>,
}

/// Draws `track` into a box `width` points wide, keeping the map's aspect.
pub fn draw(ui: &mut egui::Ui, width: f32, track: &Track<'_>) {
    let ([x0, y0], [x1, y1]) = track.bounds;
    let (w_m, h_m) = ((x1 - x0).max(1.0), (y1 - y0).max(1.0));
    let size = Vec2::new(width, width * h_m / w_m);
    let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.image(
        track.texture.id(),
        rect,
        Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
        Color32::WHITE,
    );
    // North up: world y grows up the screen.
    let at = |p: [f32; 2]| {
        Pos2::new(
            rect.left() + (p[0] - x0) / w_m * rect.width(),
            rect.top() + (y1 - p[1]) / h_m * rect.height(),
        )
    };
    if let Some((path, pick)) = track.recorded {
        for pair in path.windows(2) {
            painter.line_segment([at(pair[0]), at(pair[1])], Stroke::new(2.0, Color32::GRAY));
        }
        if let Some(&p) = path.get(pick) {
            painter.circle_stroke(at(p), 6.0, Stroke::new(2.0, Color32::YELLOW));
        }
    }
    for pair in track.path.windows(2) {
        let colour = match pair[1].1 {
            Control::Agent => AGENT,
            Control::Pilot => PERSON,
        };
        painter.line_segment([at(pair[0].0), at(pair[1].0)], Stroke::new(2.0, colour));
    }
    for &f in track.failures {
        painter.circle_filled(at(f), 4.0, Color32::RED);
    }
    if let Some(&(p, _)) = track.path.last() {
        let h = track.heading_deg.to_radians();
        let tip = at([p[0] + 6.0 * h.cos(), p[1] + 6.0 * h.sin()]);
        painter.line_segment([at(p), tip], Stroke::new(2.0, Color32::WHITE));
        painter.circle_filled(at(p), 4.0, Color32::WHITE);
    }
}
