//! Prepared layouts, so every recording opens arranged.

use rerun::blueprint::components::{Corner2D, PanelState, PlayState};
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial2DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

use super::schema::{self, flight, flight_entity};
use crate::policy::Views;

fn map_view(ids: &[String]) -> Spatial2DView {
    let mut contents = vec![format!("/{}/**", schema::MAP)];
    for id in ids {
        for leaf in [schema::PATH, schema::UAV, schema::FAILURES] {
            contents.push(format!("/{}/**", flight_entity(id, leaf)));
        }
    }
    Spatial2DView::new("Map (north up, m): blue = agent flies, orange = pilot, red = failure")
        .with_origin("/")
        .with_contents(contents)
}

fn camera_view(id: &str, views: Views) -> Spatial2DView {
    let title = match views.attention {
        Some(attention) => format!("{id}: camera + {attention}"),
        None => format!("{id}: camera"),
    };
    Spatial2DView::new(title).with_origin(format!("/{}", flight_entity(id, schema::CAMERA)))
}

/// The camera with its attention overlay, then the controller's other views.
fn camera_row(id: &str, views: Views) -> Horizontal {
    let mut row = vec![ContainerLike::from(camera_view(id, views))];
    if views.network_input {
        row.push(ContainerLike::from(
            Spatial2DView::new(format!("{id}: network input"))
                .with_origin(format!("/{}", flight_entity(id, schema::NETWORK_INPUT))),
        ));
    }
    if views.reconstruction {
        row.push(ContainerLike::from(
            Spatial2DView::new(format!("{id}: VAE reconstruction")).with_origin(format!(
                "/{}",
                flight_entity(id, schema::NETWORK_RECONSTRUCTION)
            )),
        ));
    }
    Horizontal::new(row)
}

/// The settings of a time-series view that the blueprint builders cannot set
/// (`layout::send` logs them).
pub(super) struct PlotSettings {
    /// Its value axis, when fixed.
    pub y_range: Option<[f64; 2]>,
    /// Where its legend goes (none: hidden, the title names the series).
    pub legend: Option<Corner2D>,
}

/// The title of the comparison's plot of every flight's commands.
const ALL_COMMANDS: &str = "All commands (deg/s)";

/// The settings of the time-series view called `title`: yaw-rate plots keep the ±45 deg/s
/// limit in view on one scale for every flight; only the comparison's plot of every
/// flight's commands needs a legend (its series are named by flight), and it goes to the top
/// left, above the ±45 deg/s band its range leaves free.
pub(super) fn plot_settings(title: &str) -> PlotSettings {
    match title {
        ALL_COMMANDS => PlotSettings {
            y_range: Some([-48.0, 90.0]),
            legend: Some(Corner2D::LeftTop),
        },
        t if t.contains("(deg/s)") => PlotSettings {
            y_range: Some([-48.0, 48.0]),
            legend: None,
        },
        _ => PlotSettings {
            y_range: None,
            legend: None,
        },
    }
}

fn yaw_view(name: String, ids: &[String]) -> TimeSeriesView {
    TimeSeriesView::new(name)
        .with_origin("/")
        .with_contents(ids.iter().map(|id| format!("/{}/yaw/**", flight(id))))
}

fn events_and_meta(ids: &[String]) -> Tabs {
    let events = TextLogView::new("Events").with_origin("/").with_contents(
        ids.iter()
            .map(|id| format!("/{}", flight_entity(id, schema::EVENTS))),
    );
    let mut tabs = vec![ContainerLike::from(events)];
    tabs.extend(ids.iter().map(|id| {
        ContainerLike::from(
            TextDocumentView::new(format!("{id}: metadata"))
                .with_origin(format!("/{}", flight_entity(id, schema::META))),
        )
    }));
    Tabs::new(tabs)
}

/// Panels tucked away and the time cursor following the data, so a file opens on the
/// whole flight.
fn finish(root: impl Into<ContainerLike>) -> Blueprint {
    Blueprint::new(root)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(schema::TIMELINE_SIM)
                .with_play_state(PlayState::Following),
        )
}

/// The layout of one flight: the map on the left; the camera with its attention overlay,
/// the network views, yaw rates, signals and events on the right.
pub fn flight_blueprint(id: &str, views: Views) -> Blueprint {
    let ids = [id.to_string()];
    let signals = Horizontal::new([
        ContainerLike::from(
            TimeSeriesView::new("Clearance to the nearest obstacle (m)")
                .with_origin(format!("/{}", flight_entity(id, schema::CLEARANCE))),
        ),
        ContainerLike::from(
            TimeSeriesView::new("Distance flown (m)")
                .with_origin(format!("/{}", flight_entity(id, schema::DISTANCE))),
        ),
    ]);
    let right = Vertical::new([
        ContainerLike::from(camera_row(id, views)),
        ContainerLike::from(yaw_view(
            "Yaw rate (deg/s): agent blue, pilot orange, executed white; red while the pilot flies"
                .into(),
            &ids,
        )),
        ContainerLike::from(signals),
        ContainerLike::from(events_and_meta(&ids)),
    ])
    .with_row_shares([0.35, 0.25, 0.15, 0.25]);
    finish(
        Horizontal::new([
            ContainerLike::from(map_view(&ids)),
            ContainerLike::from(right),
        ])
        .with_column_shares([0.5, 0.5]),
    )
}

/// The layout of a comparison: on top the shared map, all commands on one time axis and
/// the summary table; below, one column per flight with its camera and yaw plot. Each
/// flight comes with what its controller's recordings show.
pub fn compare_blueprint(flights: &[(String, Views)]) -> Blueprint {
    let ids: Vec<String> = flights.iter().map(|(id, _)| id.clone()).collect();
    let ids = ids.as_slice();
    let all_commands = TimeSeriesView::new(ALL_COMMANDS)
        .with_origin("/")
        .with_contents(ids.iter().flat_map(|id| {
            [
                format!("/{}", flight_entity(id, schema::YAW_AGENT)),
                format!("/{}", flight_entity(id, schema::YAW_EXECUTED)),
            ]
        }));
    let summary =
        TextDocumentView::new("Summary").with_origin(format!("/{}", schema::COMPARE_SUMMARY));
    let top = Horizontal::new([
        ContainerLike::from(map_view(ids)),
        ContainerLike::from(Vertical::new([
            ContainerLike::from(all_commands),
            ContainerLike::from(Tabs::new([
                ContainerLike::from(summary),
                ContainerLike::from(events_and_meta(ids)),
            ])),
        ])),
    ])
    .with_column_shares([0.55, 0.45]);
    let columns = Horizontal::new(flights.iter().map(|(id, views)| {
        ContainerLike::from(Vertical::new([
            ContainerLike::from(camera_view(id, *views)),
            ContainerLike::from(yaw_view(
                format!("{id}: yaw rate (deg/s), agent blue, pilot orange, executed white"),
                std::slice::from_ref(id),
            )),
        ]))
    }));
    finish(
        Vertical::new([ContainerLike::from(top), ContainerLike::from(columns)])
            .with_row_shares([0.55, 0.45]),
    )
}

/// The layout of a replay (`replay-mcap`, no map): the camera with its attention overlay
/// (and the controller's other views) on top, the controller's command, then the
/// events and metadata.
pub fn replay_blueprint(id: &str, views: Views) -> Blueprint {
    let ids = [id.to_string()];
    finish(
        Vertical::new([
            ContainerLike::from(camera_row(id, views)),
            ContainerLike::from(yaw_view("Controller command (deg/s)".into(), &ids)),
            ContainerLike::from(events_and_meta(&ids)),
        ])
        .with_row_shares([0.5, 0.3, 0.2]),
    )
}

/// The layout of a hot-spots recording: each map with its heat map (tabs) on the left; the
/// cause bar charts, each hot-spot's lead-up frames and the summary table on the right.
/// `maps` are entity names (`inspect::map_entity`); bar charts per controller or map are
/// shown when `by_controller` / `by_map` name more than one.
pub fn hotspots_blueprint(
    maps: &[String],
    hotspots: usize,
    by_controller: &[String],
    by_map: &[String],
) -> Blueprint {
    let map_tabs = Tabs::new(maps.iter().map(|m| {
        ContainerLike::from(
            Spatial2DView::new(format!("{m}: failure heat map, hot-spots (white)"))
                .with_origin(format!("/maps/{m}")),
        )
    }))
    .with_name("Maps");
    let mut charts = vec![ContainerLike::from(
        BarChartView::new("Failures per cause").with_origin("/causes/all"),
    )];
    for (group, names) in [("by_controller", by_controller), ("by_map", by_map)] {
        if names.len() > 1 {
            charts.extend(names.iter().map(|n| {
                ContainerLike::from(
                    BarChartView::new(format!("{n}: failures per cause"))
                        .with_origin(format!("/causes/{group}/{n}")),
                )
            }));
        }
    }
    let frames = Tabs::new((0..hotspots).map(|k| {
        let root = schema::hotspot(k);
        ContainerLike::from(
            Vertical::new([
                ContainerLike::from(
                    Spatial2DView::new(format!(
                        "hot-spot #{}: last 2 s before each failure",
                        k + 1
                    ))
                    .with_origin(format!("/{root}/camera")),
                ),
                ContainerLike::from(
                    TextLogView::new(format!("hot-spot #{}: failures", k + 1))
                        .with_origin(format!("/{root}/info")),
                ),
            ])
            .with_row_shares([0.8, 0.2])
            .with_name(format!("hot-spot #{}", k + 1)),
        )
    }))
    .with_name("Hot-spots: lead-up frames");
    let summary =
        TextDocumentView::new("Summary").with_origin(format!("/{}", schema::HOTSPOTS_SUMMARY));
    let right = Vertical::new([
        ContainerLike::from(Tabs::new(charts).with_name("Failures per cause")),
        ContainerLike::from(frames),
        ContainerLike::from(summary),
    ])
    .with_row_shares([0.3, 0.4, 0.3])
    .with_name("Causes, hot-spots, summary");
    Blueprint::new(
        Horizontal::new([ContainerLike::from(map_tabs), ContainerLike::from(right)])
            .with_column_shares([0.55, 0.45])
            .with_name("Crash hot-spots"),
    )
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
    .with_time_panel(
        TimePanel::new()
            .with_state(PanelState::Collapsed)
            .with_timeline(schema::TIMELINE_HOTSPOT)
            .with_play_state(PlayState::Playing),
    )
}
