//! Writes a sample report from synthetic data (a route loop with two
//! distorted sections and a rotation test) to look at in a browser.
//!
//!     cargo run -p report --example sample_report -- [out.html] [route_samples] [rotation_samples]

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args.first().map_or("sample_report.html", String::as_str);
    let count =
        |k: usize, default: usize| args.get(k).and_then(|s| s.parse().ok()).unwrap_or(default);
    let data = report::sample::sample_data(count(1, 12_000), count(2, 3_000));
    match report::render_html(&data)
        .map_err(|e| e.to_string())
        .and_then(|html| {
            std::fs::write(out, &html).map_err(|e| format!("writing {out}: {e}"))?;
            Ok(html.len())
        }) {
        Ok(bytes) => {
            eprintln!("wrote {out} ({bytes} bytes)");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
