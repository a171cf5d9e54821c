//! Prepared layouts, so every recording opens arranged.

use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial2DView, Tabs, TextDocumentView, TextLogView,
    TimeSeriesView, Vertical,
};

use super::schema::{self, flight, flight_entity};

/// The layout of a recording of one or more flights: the shared map on the left; yaw
/// rates, signals and events on the right.
pub fn flights_blueprint(ids: &[String]) -> Blueprint {
    let mut map_contents = vec![format!("/{}/**", schema::MAP)];
    for id in ids {
        for leaf in [schema::PATH, schema::UAV, schema::FAILURES] {
            map_contents.push(format!("/{}", flight_entity(id, leaf)));
        }
    }
    let map = Spatial2DView::new("Map (north up, metres)")
        .with_origin("/")
        .with_contents(map_contents);
    let yaw = TimeSeriesView::new("Yaw rate (deg/s): agent, pilot, executed; pilot in control")
        .with_origin("/")
        .with_contents(ids.iter().map(|id| format!("/{}/yaw/**", flight(id))));
    let signals = TimeSeriesView::new("Distance and clearance (m)")
        .with_origin("/")
        .with_contents(ids.iter().map(|id| format!("/{}/signals/**", flight(id))));
    let events = TextLogView::new("Events").with_origin("/").with_contents(
        ids.iter()
            .map(|id| format!("/{}", flight_entity(id, schema::EVENTS))),
    );
    let meta = Tabs::new(ids.iter().map(|id| {
        ContainerLike::from(
            TextDocumentView::new(format!("{id}: metadata"))
                .with_origin(format!("/{}", flight_entity(id, schema::META))),
        )
    }));
    let right = Vertical::new([
        ContainerLike::from(yaw),
        ContainerLike::from(signals),
        ContainerLike::from(Tabs::new([
            ContainerLike::from(events),
            ContainerLike::from(meta),
        ])),
    ])
    .with_row_shares([0.4, 0.25, 0.35]);
    Blueprint::new(
        Horizontal::new([ContainerLike::from(map), ContainerLike::from(right)])
            .with_column_shares([0.55, 0.45]),
    )
}
