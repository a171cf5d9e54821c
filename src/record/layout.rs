//! Sending a prepared layout into a recording, with the plot settings that rerun 0.36's
//! Rust blueprint builders cannot set: each time-series view's time range (the whole flight,
//! not the viewer's default of 30 s either side of the cursor for data over a minute), its
//! value range, and its legend. They are logged into the layout's own blueprint store,
//! beside the views they belong to, as rerun's Python SDK does.

use rerun::blueprint::components::{Corner2D, ViewClass};
use rerun::blueprint::{Blueprint, BlueprintActivation};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    PlotLegend, ScalarAxis, TimeAxis, ViewBlueprint,
};
use rerun::log::{Chunk, LogMsg};
use rerun::{RecordingStream, RecordingStreamBuilder};

use super::RecordError;
use super::blueprint::{PlotSettings, plot_settings};
use super::schema;

/// Sends `blueprint` into `stream`, made active, with the plot settings of its
/// time-series views (`blueprint::plot_settings`).
pub fn send(stream: &RecordingStream, blueprint: &Blueprint) -> Result<(), RecordError> {
    let (capture, storage) = RecordingStreamBuilder::new(schema::APP_ID).memory()?;
    blueprint.send(&capture, BlueprintActivation::default())?;
    flush(&capture)?;
    let mut messages = Vec::new();
    let mut activation = None;
    for msg in storage.take() {
        match msg {
            LogMsg::BlueprintActivationCommand(cmd) => activation = Some(cmd),
            msg if msg.store_id().is_blueprint() => messages.push(msg),
            _ => {}
        }
    }
    let Some(activation) = activation else {
        // rerun always activates what it sends; without that there is nothing to extend.
        return Ok(());
    };
    let plots = time_series_views(&messages);
    let (settings, storage) = RecordingStreamBuilder::new(schema::APP_ID)
        .recording_id(activation.blueprint_id.recording_id().clone())
        .blueprint()
        .memory()?;
    settings.set_time_sequence("blueprint", 0);
    for (path, name) in plots {
        let PlotSettings { y_range, legend } = plot_settings(&name);
        settings.log(
            format!("{path}/TimeAxis"),
            &TimeAxis::new().with_view_range(rerun::datatypes::TimeRange::EVERYTHING),
        )?;
        if let Some([lo, hi]) = y_range {
            settings.log(
                format!("{path}/ScalarAxis"),
                &ScalarAxis::new().with_range(rerun::components::Range1D::new(lo, hi)),
            )?;
        }
        let legend_archetype = match legend {
            Some(corner) => PlotLegend::new().with_corner(corner).with_visible(true),
            None => PlotLegend::new()
                .with_corner(Corner2D::LeftTop)
                .with_visible(false),
        };
        settings.log(format!("{path}/PlotLegend"), &legend_archetype)?;
    }
    flush(&settings)?;
    // The store was announced with the layout; only its new rows are added.
    messages.extend(
        storage
            .take()
            .into_iter()
            .filter(|m| matches!(m, LogMsg::ArrowMsg(..))),
    );
    stream.send_blueprint(messages, activation);
    Ok(())
}

fn flush(stream: &RecordingStream) -> Result<(), RecordError> {
    stream
        .flush_blocking()
        .map_err(|e| RecordError::flush("(the layout)".into(), e))
}

/// The entity path and name of every time-series view in the layout's messages.
fn time_series_views(messages: &[LogMsg]) -> Vec<(String, String)> {
    let class = ViewBlueprint::descriptor_class_identifier().component;
    let name = ViewBlueprint::descriptor_display_name().component;
    let mut views = Vec::new();
    for msg in messages {
        let LogMsg::ArrowMsg(_, arrow) = msg else {
            continue;
        };
        let Ok(chunk) = Chunk::from_arrow_msg(arrow) else {
            continue;
        };
        let is_plot = chunk
            .iter_component::<ViewClass>(class)
            .flat_map(|batch| batch.to_vec())
            .any(|c| c.as_str() == "TimeSeries");
        if !is_plot {
            continue;
        }
        let title = chunk
            .iter_component::<rerun::components::Name>(name)
            .flat_map(|batch| batch.to_vec())
            .next()
            .map(|n| n.as_str().to_string())
            .unwrap_or_default();
        views.push((chunk.entity_path().to_string(), title));
    }
    views
}
