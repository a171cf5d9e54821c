//! The top-down map: river outline, centerline and vegetation, logged once as static data.

use rerun::{
    EncodedImage, Image, LineStrips2D, Points2D, RecordingStream, RecordingStreamResult,
    Transform3D,
};

use super::colors::{self, srgb};
use super::schema;
use crate::observation::Frame;
use crate::world::{Species, World};

/// A world point in map-image coordinates (x east, y south).
pub fn map_xy(x: f32, y: f32) -> [f32; 2] {
    [x, -y]
}

/// Logs the world's map under `map/`, with the rendered top-down view beneath it when given
/// (an image covering `World::bounds`, north up).
pub fn log_map(
    rec: &RecordingStream,
    world: &World,
    topdown: Option<&Frame>,
) -> RecordingStreamResult<()> {
    if let Some(img) = topdown {
        let (lo, hi) = world.bounds;
        let scale = [
            (hi.x - lo.x) / img.width as f32,
            (hi.y - lo.y) / img.height as f32,
            1.0,
        ];
        let corner = map_xy(lo.x, hi.y);
        rec.log_static(
            schema::MAP_TOPDOWN,
            &Transform3D::from_translation_scale([corner[0], corner[1], 0.0], scale),
        )?;
        // JPEG keeps a 2048-pixel map at a few hundred kB; fall back to raw pixels.
        match super::images::jpeg(img) {
            Ok(bytes) => rec.log_static(
                schema::MAP_TOPDOWN,
                &EncodedImage::from_file_contents(bytes).with_draw_order(-10.0),
            )?,
            Err(_) => rec.log_static(
                schema::MAP_TOPDOWN,
                &Image::from_rgb24(img.rgb.clone(), [img.width, img.height]).with_draw_order(-10.0),
            )?,
        }
    }
    let r = &world.river;
    let range = 0..r.points.len();
    let bank = |side: f32| -> Vec<[f32; 2]> {
        range
            .clone()
            .step_by(2)
            .map(|i| {
                let p = r.point_in_world(r.s_at_index(i), side * r.width[i] * 0.5);
                map_xy(p.x, p.y)
            })
            .collect()
    };
    rec.log_static(
        schema::MAP_WATER,
        &LineStrips2D::new([bank(1.0), bank(-1.0)])
            .with_colors([colors::WATER])
            .with_radii([0.12]),
    )?;
    let centre: Vec<[f32; 2]> = r.points[r.flown_range()]
        .iter()
        .step_by(4)
        .map(|p| map_xy(p.x, p.y))
        .collect();
    rec.log_static(
        schema::MAP_CENTERLINE,
        &LineStrips2D::new([centre])
            .with_colors([colors::CENTERLINE])
            .with_radii([0.08]),
    )?;

    let pal = &world.appearance.palette;
    let trees = &world.vegetation.trees;
    rec.log_static(
        schema::MAP_TREES,
        &Points2D::new(
            trees
                .iter()
                .map(|t| map_xy(t.canopy_centre.x, t.canopy_centre.y)),
        )
        .with_radii(trees.iter().map(|t| t.canopy_radius_h_m))
        .with_colors(trees.iter().map(|t| {
            srgb(match t.species {
                Species::Broadleaf => pal.broadleaf,
                Species::Conifer => pal.conifer,
                Species::Birch => pal.birch,
            })
        }))
        .with_draw_order(1.0),
    )?;
    rec.log_static(
        schema::MAP_TRUNKS,
        &LineStrips2D::new(trees.iter().map(|t| {
            [
                map_xy(t.base.x, t.base.y),
                map_xy(t.canopy_centre.x, t.canopy_centre.y),
            ]
        }))
        .with_radii(trees.iter().map(|t| t.trunk_radius_m))
        .with_colors([colors::TRUNK])
        .with_draw_order(2.0),
    )?;
    let bushes = &world.vegetation.bushes;
    rec.log_static(
        schema::MAP_BUSHES,
        &Points2D::new(bushes.iter().map(|b| map_xy(b.centre.x, b.centre.y)))
            .with_radii(bushes.iter().map(|b| b.radius_h_m))
            .with_colors([srgb(pal.bush)])
            .with_draw_order(1.0),
    )?;
    let branches = &world.vegetation.branches;
    rec.log_static(
        schema::MAP_BRANCHES,
        &LineStrips2D::new(
            branches
                .iter()
                .map(|b| [map_xy(b.start.x, b.start.y), map_xy(b.end.x, b.end.y)]),
        )
        .with_radii([0.12])
        .with_colors([colors::BRANCH])
        .with_labels(
            branches
                .iter()
                .map(|b| format!("branch {:.1} m up", 0.5 * (b.start.z + b.end.z))),
        )
        // Heights on hover: dozens of always-on labels would hide the failure markers.
        .with_show_labels(false)
        .with_draw_order(3.0),
    )?;
    Ok(())
}
