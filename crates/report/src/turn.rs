//! The 3-D cloud you can turn: raw and calibrated points, thinned to a few
//! thousand, with the reference sphere as a wireframe, drawn on a canvas by
//! one small inline script (no library). The points travel as base64 of
//! little-endian 16-bit integers (about 8 bytes a point). The figure is
//! hidden until the script runs, so without scripts the page shows only the
//! static projections of the cloud figure.

use std::fmt::Write;

use crate::data::RunData;
use crate::html::{escape, num};

/// Most points of each cloud (raw, calibrated).
pub(crate) const MAX_POINTS: usize = 2000;

/// Base64 (RFC 4648, padded).
fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ABC[(n >> (18 - 6 * k)) as usize & 63]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The kept points of `vs` (an even stride, finite only), relative to
/// `centre`, quantised to ±32767 of `scale`: (base64, scale).
fn encode(vs: &[[f64; 3]], centre: [f64; 3]) -> (String, f64) {
    let stride = vs.len().div_ceil(MAX_POINTS).max(1);
    let kept: Vec<[f64; 3]> = vs
        .iter()
        .step_by(stride)
        .filter(|v| v.iter().all(|x| x.is_finite()))
        .map(|v| [v[0] - centre[0], v[1] - centre[1], v[2] - centre[2]])
        .collect();
    let scale = kept
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let mut bytes = Vec::with_capacity(kept.len() * 6);
    for v in &kept {
        for x in v {
            bytes.extend_from_slice(&((x / scale * 32767.0).round() as i16).to_le_bytes());
        }
    }
    (base64(&bytes), scale)
}

/// The mid-range of each axis (the raw cloud's centre, near the hard iron).
fn mid_range(vs: &[[f64; 3]]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let (lo, hi) = vs
            .iter()
            .map(|v| v[k])
            .filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
        if lo.is_finite() {
            (lo + hi) / 2.0
        } else {
            0.0
        }
    })
}

/// The turnable figure of a run (None without a calibrated field); `id` is
/// the element id.
pub(crate) fn figure(run: &RunData, id: &str, unit: &str) -> Option<String> {
    if run.calibrated.is_empty() || run.raw.is_empty() {
        return None;
    }
    let centre = mid_range(&run.raw);
    let (raw, raw_scale) = encode(&run.raw, centre);
    let (cal, cal_scale) = encode(&run.calibrated, [0.0; 3]);
    let f = {
        let (s, n) = run
            .f_ref
            .iter()
            .filter(|v| v.is_finite())
            .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
        if n > 0 {
            s / n as f64
        } else {
            f64::NAN
        }
    };
    let mut h = String::new();
    let _ = write!(
        h,
        "<figure class=\"turn\" id=\"{id}\" data-figure=\"cloud-3d\" hidden>\n\
         <canvas width=\"1200\" height=\"600\" data-raw=\"{raw}\" data-raw-scale=\"{raw_scale:e}\" \
         data-cal=\"{cal}\" data-cal-scale=\"{cal_scale:e}\" data-f=\"{}\"></canvas>\n\
         <figcaption><b>3-D cloud, turnable.</b> Drag (or swipe) to turn; the view is also set by the address, e.g. <code>#view=30,20</code> (azimuth, elevation in degrees). \
         Left: raw, about its centre ({}, {}, {}); right: calibrated, with the sphere of radius mean F = {} (wireframe) it should lie on. \
         Every {}th sample, {unit}, in the sensor frame; its axes X red, Y green, Z blue.</figcaption>\n</figure>\n",
        if f.is_finite() { format!("{f:e}") } else { String::new() },
        num(centre[0]),
        num(centre[1]),
        num(centre[2]),
        num(f),
        run.raw.len().div_ceil(MAX_POINTS).max(1),
        unit = escape(unit),
    );
    Some(h)
}

/// The one script of the page: draws every `figure.turn` and turns them together.
pub(crate) const SCRIPT: &str = r##"<script>
(function () {
  "use strict";
  var figs = document.querySelectorAll("figure.turn");
  if (!figs.length) return;
  var view = [30, 20];
  function fromHash() {
    var m = /view=(-?[0-9.]+),(-?[0-9.]+)/.exec(location.hash);
    if (m) view = [+m[1], Math.max(-90, Math.min(90, +m[2]))];
    return !!m;
  }
  function decode(s) {
    var b = atob(s), n = b.length >> 1, o = new Float32Array(n);
    for (var i = 0; i < n; i++) {
      var v = b.charCodeAt(2 * i) | (b.charCodeAt(2 * i + 1) << 8);
      o[i] = (v > 32767 ? v - 65536 : v) / 32767;
    }
    return o;
  }
  function sphere(r) {
    var lines = [], k, j, a, b;
    for (k = -60; k <= 60; k += 30) {
      var ring = [];
      for (j = 0; j <= 48; j++) {
        a = j * Math.PI / 24; b = k * Math.PI / 180;
        ring.push([r * Math.cos(b) * Math.cos(a), r * Math.cos(b) * Math.sin(a), r * Math.sin(b)]);
      }
      lines.push(ring);
    }
    for (k = 0; k < 180; k += 30) {
      var mer = [];
      for (j = 0; j <= 48; j++) {
        a = k * Math.PI / 180; b = j * Math.PI / 24;
        mer.push([r * Math.sin(b) * Math.cos(a), r * Math.sin(b) * Math.sin(a), r * Math.cos(b)]);
      }
      lines.push(mer);
    }
    return lines;
  }
  var panels = [];
  figs.forEach(function (fig) {
    var c = fig.querySelector("canvas"), d = c.dataset;
    var f = parseFloat(d.f);
    var calScale = parseFloat(d.calScale);
    panels.push({
      canvas: c,
      clouds: [
        { pts: decode(d.raw), scale: parseFloat(d.rawScale), color: "rgba(232,122,27,0.55)", title: "raw", wire: null },
        { pts: decode(d.cal), scale: calScale, color: "rgba(31,119,180,0.55)", title: "calibrated",
          wire: isFinite(f) ? sphere(f / calScale) : null }
      ]
    });
    fig.hidden = false;
  });
  function draw() {
    var az = view[0] * Math.PI / 180, el = view[1] * Math.PI / 180;
    var ca = Math.cos(az), sa = Math.sin(az), ce = Math.cos(el), se = Math.sin(el);
    panels.forEach(function (p) {
      var c = p.canvas, g = c.getContext("2d"), w = c.width / 2, h = c.height;
      g.fillStyle = "#fff"; g.fillRect(0, 0, c.width, h);
      p.clouds.forEach(function (cl, k) {
        var ox = k * w + w / 2, oy = h / 2, s = Math.min(w, h) * 0.42;
        function at(x, y, z) {
          var x1 = x * ca - y * sa, y1 = x * sa + y * ca;
          return [ox + s * x1, oy - s * (y1 * se + z * ce)];
        }
        g.lineWidth = 1;
        if (cl.wire) {
          g.strokeStyle = "rgba(34,34,34,0.35)";
          cl.wire.forEach(function (line) {
            g.beginPath();
            line.forEach(function (q, i) { var v = at(q[0], q[1], q[2]); if (i) g.lineTo(v[0], v[1]); else g.moveTo(v[0], v[1]); });
            g.stroke();
          });
        }
        ["#d62728", "#2ca02c", "#1f77b4"].forEach(function (col, a) {
          var e = [0, 0, 0]; e[a] = 1.1;
          var o = at(0, 0, 0), v = at(e[0], e[1], e[2]);
          g.strokeStyle = col; g.lineWidth = 2; g.beginPath(); g.moveTo(o[0], o[1]); g.lineTo(v[0], v[1]); g.stroke();
          g.fillStyle = col; g.font = "14px sans-serif"; g.fillText("XYZ"[a], v[0] + 4, v[1] - 4);
        });
        g.fillStyle = cl.color;
        var q = cl.pts;
        for (var i = 0; i + 2 < q.length; i += 3) {
          var v = at(q[i], q[i + 1], q[i + 2]);
          g.fillRect(v[0] - 1.5, v[1] - 1.5, 3, 3);
        }
        g.fillStyle = "#222"; g.font = "bold 16px sans-serif";
        g.fillText(cl.title + "  (azimuth " + view[0].toFixed(0) + "°, elevation " + view[1].toFixed(0) + "°)", k * w + 12, 22);
      });
      var px = g.getImageData(0, 0, c.width, h).data, inked = 0;
      for (var j = 0; j < px.length; j += 4) if (px[j] < 250 || px[j + 1] < 250 || px[j + 2] < 250) inked++;
      c.setAttribute("data-drawn", inked);
      c.setAttribute("data-view", view[0].toFixed(1) + "," + view[1].toFixed(1));
    });
  }
  var drag = null;
  panels.forEach(function (p) {
    var c = p.canvas;
    c.style.touchAction = "none";
    c.addEventListener("pointerdown", function (e) { drag = [e.clientX, e.clientY]; c.setPointerCapture(e.pointerId); });
    c.addEventListener("pointermove", function (e) {
      if (!drag) return;
      view[0] = (view[0] - (e.clientX - drag[0]) * 0.5) % 360;
      view[1] = Math.max(-90, Math.min(90, view[1] + (e.clientY - drag[1]) * 0.5));
      drag = [e.clientX, e.clientY];
      draw();
    });
    c.addEventListener("pointerup", function () {
      drag = null;
      history.replaceState(null, "", "#view=" + view[0].toFixed(0) + "," + view[1].toFixed(0));
    });
  });
  window.addEventListener("hashchange", function () { if (fromHash()) draw(); });
  fromHash();
  draw();
})();
</script>
"##;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn clouds_are_thinned_and_quantised() {
        let vs: Vec<[f64; 3]> = (0..10_000).map(|i| [i as f64, -(i as f64), 1.0]).collect();
        let (s, scale) = encode(&vs, [0.0; 3]);
        assert_eq!(scale, 9995.0);
        // 2000 points of 6 bytes, base64.
        assert_eq!(s.len(), 2000 * 6 / 3 * 4);
    }
}
