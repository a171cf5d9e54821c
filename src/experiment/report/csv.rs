//! The report's numbers as CSV files, one per figure or table.

use std::fmt::Write as _;
use std::path::Path;

use super::numbers::{Counted, Numbers};
use super::{ReportError, write};

pub(super) fn write_csvs(dir: &Path, n: &Numbers) -> Result<(), ReportError> {
    let mut fig11 = String::from("controller,difficulty,iteration,mean,std,pilots\n");
    for (c, per) in &n.fig11 {
        for (d, v) in per {
            for (k, m) in v.iter().enumerate() {
                let _ = writeln!(
                    fig11,
                    "{c},{d},{},{:.5},{:.5},{}",
                    k + 1,
                    m.mean,
                    m.std,
                    m.n
                );
            }
        }
    }
    write(dir, "fig11_intervention_rate.csv", fig11.as_bytes())?;
    let mut t3 = String::from(
        "claim,part,mean_claimed_larger,mean_other,n_larger,n_other,t,df,p,hedges_g,outcome\n",
    );
    let num = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.5}"));
    for c in &n.claims {
        for part in &c.parts {
            let [a, b] = part
                .means
                .map_or([None, None], |m| [Some(m[0]), Some(m[1])]);
            let _ = writeln!(
                t3,
                "{},\"{}\",{},{},{},{},{},{},{},{},{:?}",
                c.id,
                part.what,
                num(a),
                num(b),
                part.n[0],
                part.n[1],
                num(part.t),
                num(part.df),
                num(part.p),
                num(part.g),
                part.outcome
            );
        }
    }
    write(dir, "claims.csv", t3.as_bytes())?;
    let mut pilots = String::from("pilot,level,controller,iteration,label_roughness_dps\n");
    for r in &n.pilots {
        for (k, v) in r.roughness_dps.iter().enumerate() {
            let _ = writeln!(
                pilots,
                "{},{:?},{},{k},{}",
                r.pilot,
                r.level,
                r.controller,
                v.map_or(String::new(), |x| format!("{x:.4}"))
            );
        }
    }
    write(dir, "pilots_roughness.csv", pilots.as_bytes())?;
    let mut f12 = String::from("pilot,mean_m,std_m,trials\n");
    for (l, m) in &n.fig12 {
        let _ = writeln!(f12, "{l},{:.2},{:.2},{}", m.mean, m.std, m.n);
    }
    write(dir, "fig12_max_distance.csv", f12.as_bytes())?;
    let counted = |c: &Counted| {
        format!(
            "{},{},{:.2},{:.2},{},{}",
            c.flights,
            c.failures,
            c.agent_distance_m,
            c.per_failure_m,
            c.ci90_m[0].map_or(String::new(), |x| format!("{x:.2}")),
            c.ci90_m[1].map_or(String::new(), |x| format!("{x:.2}"))
        )
    };
    const COUNTED: &str =
        "flights,failures,agent_distance_m,distance_per_failure_m,ci90_low_m,ci90_high_m";
    let mut f13 = format!("pilot,{COUNTED}\n");
    for (l, c) in &n.fig13 {
        let _ = writeln!(f13, "{l},{}", counted(c));
    }
    write(dir, "fig13_distance_per_failure.csv", f13.as_bytes())?;
    let mut t4 = String::from("controller,mean_ms,std_ms,pilots\n");
    for (c, m) in &n.table4 {
        let _ = writeln!(t4, "{c},{:.4},{:.4},{}", m.mean, m.std, m.n);
    }
    write(dir, "table4_processing_time.csv", t4.as_bytes())?;
    let mut f16 = format!("controller,pilot,light,{COUNTED}\n");
    for (c, v) in &n.fig16 {
        for (l, d) in v {
            let _ = writeln!(f16, "{c},{},{l},{}", n.best[c], counted(d));
        }
    }
    write(dir, "fig16_light.csv", f16.as_bytes())?;
    let mut f17 = format!("controller,pilot,height_m,{COUNTED}\n");
    for (c, v) in &n.fig17 {
        for (h, d) in v {
            let _ = writeln!(f17, "{c},{},{h},{}", n.best[c], counted(d));
        }
    }
    write(dir, "fig17_height.csv", f17.as_bytes())?;
    let f = &n.fig18;
    let f18 = format!(
        "controller,training_map_m,test_map_m,route_error_m\nvae,{},{},\nteach_repeat,{:.2},{:.2},{:.3}\n",
        f.vae_training_map_m
            .map_or(String::new(), |d| format!("{d:.2}")),
        f.vae_test_map_m
            .map_or(String::new(), |d| format!("{d:.2}")),
        f.teach_repeat.training_map_m,
        f.teach_repeat.test_map_m,
        f.teach_repeat.route_error_m
    );
    write(dir, "fig18_teach_repeat.csv", f18.as_bytes())?;
    let mut sim = String::from("pair,at,rmse,ssim,phash_bits\n");
    for (pair, v) in [
        ("train_vs_test", &n.similarity.train_vs_test),
        ("train_vs_train", &n.similarity.train_vs_train),
    ] {
        for s in v {
            let _ = writeln!(
                sim,
                "{pair},{},{:.4},{:.4},{}",
                s.at, s.rmse, s.ssim, s.phash_bits
            );
        }
    }
    write(dir, "map_similarity.csv", sim.as_bytes())?;
    Ok(())
}
