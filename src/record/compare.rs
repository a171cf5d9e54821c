//! The summary table of a comparison, as a markdown document in the recording.

use rerun::{MediaType, RecordingStream, TextDocument};

use super::RecordError;
use super::schema;
use crate::episode::Summary;

/// The comparison table in markdown: one row per flight.
pub fn summary_table(title: &str, rows: &[(String, Summary)]) -> String {
    let mut md = format!(
        "# {title}\n\n| flight | distance before the first failure (m) | along the river (m) | reached the end | failures (causes) | interventions | pilot time (%) |\n|---|---:|---:|:---:|---|---:|---:|\n"
    );
    for (id, s) in rows {
        let causes: Vec<&str> = s.failures.iter().map(|f| f.cause.name()).collect();
        let pilot_share = 100.0 * s.pilot_time_s / s.sim_time_s.max(1e-6);
        md.push_str(&format!(
            "| {id} | {:.1} | {:.1} | {} | {} {} | {} | {:.0} |\n",
            s.distance_before_first_failure_m,
            s.progress_m,
            if s.finished { "yes" } else { "no" },
            s.failures.len(),
            if causes.is_empty() {
                String::new()
            } else {
                format!("({})", causes.join(", "))
            },
            s.interventions,
            pilot_share,
        ));
    }
    md
}

/// Logs the comparison table.
pub fn log_summary_table(
    rec: &RecordingStream,
    title: &str,
    rows: &[(String, Summary)],
) -> Result<(), RecordError> {
    rec.log_static(
        schema::COMPARE_SUMMARY,
        &TextDocument::new(summary_table(title, rows)).with_media_type(MediaType::markdown()),
    )?;
    Ok(())
}
