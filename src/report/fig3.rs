//! Fig. 3: the standard model, Eq. (10), read as Fig. 2 is.

use super::fig2::{Reading, reading};
use super::{read_rows, render, wave_length, write_csv};
use crate::io::plot;
use serde_json::json;
use std::path::Path;

pub fn section(out: &Path, accel: Option<&Reading>) -> anyhow::Result<String> {
    let Some(rows) = read_rows(out, "fig3-hertz") else {
        return render("fig3", json!({ "found": false }));
    };
    let r = reading(&rows, None, &wave_length);
    let mut csv = String::from("reading,case,runs,lambda_s0,ci95_lambda_s0,alpha,ci95_alpha\n");
    let fits = r.fit_rows(&mut csv, "hertz");
    write_csv(out, "fig3_fits.csv", &csv)?;
    // The slopes of both laws, for "the same law?".
    let slopes: Option<Vec<String>> = accel.map(|a| {
        let hertz = r.fits.iter().map(|f| ("Hertz", f));
        let wca = a.fits.iter().filter(|f| !f.0.contains("all")).map(|f| ("WCA", f));
        hertz
            .chain(wca)
            .map(|(law, (name, _, fit))| match fit {
                Some(f) => format!(
                    "{law}, {name}: alpha = {:.1} ± {:.1}, lambda_s0 = {:.1} ± {:.1}",
                    f.slope,
                    f.ci(f.se_slope),
                    f.intercept,
                    f.ci(f.se_intercept)
                ),
                None => format!("{law}, {name}: fewer than 3 runs with waves, no fit"),
            })
            .collect()
    });
    let series = r.case_series(&|name| name.to_string());
    plot::png(&out.join("fig3_lambda.png"), (1100, 520), |a| {
        let axes = ("g_s / (2 pi)^2", "lambda / d");
        plot::xy_chart(a, "Fig. 3, Hertz k = 1.82e4: lambda vs g_s", axes, (0.4, 2.6), (0.0, 70.0), &series)
    })?;
    render("fig3", json!({ "found": true, "points": r.point_rows(), "fits": fits, "slopes": slopes }))
}
