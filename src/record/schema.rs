//! The recording schema: entity paths and timelines, defined once. `docs/recording-schema.md`
//! documents them; tests read recordings back by these names.
//!
//! The map is drawn in map-image coordinates: x east, y south (−world y), metres, so a
//! 2D view shows north up.

/// Application id of every rivernav recording (binds blueprints to recordings).
pub const APP_ID: &str = "rivernav";
/// Sim time since the flight began, seconds.
pub const TIMELINE_SIM: &str = "sim_time";
/// Control step index.
pub const TIMELINE_STEP: &str = "step";

/// The map seen from above (static).
pub const MAP: &str = "map";
/// The rendered top-down view of the whole map.
pub const MAP_TOPDOWN: &str = "map/topdown";
/// Water outline: left and right banks.
pub const MAP_WATER: &str = "map/river/banks";
/// River centerline.
pub const MAP_CENTERLINE: &str = "map/river/centerline";
/// Tree canopies, as discs.
pub const MAP_TREES: &str = "map/trees";
/// Tree trunks.
pub const MAP_TRUNKS: &str = "map/trunks";
/// Thin overhanging branches.
pub const MAP_BRANCHES: &str = "map/branches";
/// Bushes.
pub const MAP_BUSHES: &str = "map/bushes";

/// The subtree of one flight: `flights/<id>`.
pub fn flight(id: &str) -> String {
    format!("flights/{id}")
}
/// Entity under a flight's subtree.
pub fn flight_entity(id: &str, leaf: &str) -> String {
    format!("flights/{id}/{leaf}")
}

/// Flown path, one strip per control span (static, written at the end).
pub const PATH: &str = "path";
/// The UAV's position over time.
pub const UAV: &str = "uav";
/// Failure markers labelled with their cause (static).
pub const FAILURES: &str = "failures";
/// Agent's commanded yaw rate, deg/s.
pub const YAW_AGENT: &str = "yaw/agent";
/// Pilot's yaw rate, deg/s.
pub const YAW_PILOT: &str = "yaw/pilot";
/// Executed yaw rate, deg/s.
pub const YAW_EXECUTED: &str = "yaw/executed";
/// 1 while the pilot flies, 0 while the agent does.
pub const PILOT_IN_CONTROL: &str = "yaw/pilot_in_control";
/// Distance flown, m.
pub const DISTANCE: &str = "signals/distance";
/// Clearance to the nearest obstacle, m.
pub const CLEARANCE: &str = "signals/clearance";
/// Takeover, hand-back, failure and success events.
pub const EVENTS: &str = "events";
/// The flight's outcome (`episode::Summary` as JSON in a text document, static).
pub const SUMMARY: &str = "summary";
/// Metadata to re-simulate the flight (JSON in a text document, static).
pub const META: &str = "meta";
/// The camera's view: the frame (JPEG) with overlays under it.
pub const CAMERA: &str = "camera";
/// Camera frame, JPEG-encoded.
pub const CAMERA_FRAME: &str = "camera/frame";
/// Grad-CAM (or the ridge's window contributions) as a translucent overlay on the frame.
pub const CAMERA_ATTENTION: &str = "camera/attention";
/// The network's 64×64 input.
pub const NETWORK_INPUT: &str = "network/input";
/// The VAE's reconstruction of the input.
pub const NETWORK_RECONSTRUCTION: &str = "network/reconstruction";
/// The UAV's camera frustum on the map.
pub const FRUSTUM: &str = "uav/frustum";

/// Summary table of a comparison (markdown, static).
pub const COMPARE_SUMMARY: &str = "compare/summary";

/// Timeline of a hot-spots recording's lead-up frames (one tick per frame).
pub const TIMELINE_HOTSPOT: &str = "hotspot_frame";
/// Counts and hot-spots of a hot-spots recording (markdown, static).
pub const HOTSPOTS_SUMMARY: &str = "hotspots/summary";

/// Root of hot-spot `k`'s lead-up frames (from 0; shown as #k+1).
pub fn hotspot(k: usize) -> String {
    format!("hotspots/{}", k + 1)
}
