// ReportHtml: the page. One self-contained file: inline CSS, inline SVG, no
// script and no external resource, so it opens from disk anywhere. Every
// figure and table has an id (the Chromium test looks them up):
//   tables:  table-summary, table-markers, table-regions, table-per-marker, table-surfaces, table-loop,
//            table-parameters, table-stages, table-provenance, table-inputs; list: warnings
//   figures: fig-marker-error-time, fig-surface-distance, fig-vp-loop, fig-parameters
// Errors are shown in mm (the JSON and CSV files stay in SI).
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "report_data.h"
#include "svg_plot.h"

namespace respira::report {

namespace {

std::string Mm(double m) { return FormatNumber(m * 1e3, 3); }

std::string Td(const std::string& s, const char* cls = nullptr) {
  return std::string("<td") + (cls ? std::string(" class=\"") + cls + "\"" : "") + ">" + s + "</td>";
}

std::string StatsCells(const ErrorStats& s) {
  return Td(Mm(s.mean_m), "num") + Td(Mm(s.rms_m), "num") + Td(Mm(s.max_m), "num") + Td(Mm(s.p95_m), "num");
}

const char* kStyle = R"(
body { font-family: sans-serif; margin: 24px auto; max-width: 1180px; color: #111; background: #fff; }
h1 { font-size: 24px; } h2 { font-size: 19px; margin-top: 32px; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; } th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.bad { color: #b00020; font-weight: bold; } td.good { color: #006b3c; }
.note { color: #555; font-size: 13px; } figure { margin: 8px 0 20px; } figcaption { font-size: 13px; color: #333; }
ul#warnings li { color: #8a4b00; }
)";

std::string StatesTable(const std::string& id, const std::string& first_column,
                        const std::vector<std::pair<std::string, const StateErrors*>>& rows) {
  std::ostringstream h;
  h << "<table id=\"" << id << "\"><tr><th rowspan=\"2\">" << first_column << "</th>"
    << "<th colspan=\"4\">generic (mm)</th><th colspan=\"4\">registered (mm)</th><th colspan=\"4\">calibrated "
       "(mm)</th></tr><tr>";
  for (int k = 0; k < 3; ++k) h << "<th>mean</th><th>RMS</th><th>max</th><th>p95</th>";
  h << "</tr>\n";
  for (const auto& [name, e] : rows)
    h << "<tr>" << Td(EscapeXml(name)) << StatsCells(e->generic) << StatsCells(e->registered)
      << StatsCells(e->calibrated) << "</tr>\n";
  h << "</table>\n";
  return h.str();
}

// Shaded phases on the marker clock: phase k spans [t_k, t_k+1) (the last
// one to the end of the data).
void AddPhaseBands(SvgPlot* plot, const ReportData& d, double t_end) {
  for (size_t k = 0; k < d.phase_times_s.size(); ++k) {
    const double a = d.phase_times_s[k] + d.marker_time_offset_s;
    const double b = k + 1 < d.phase_times_s.size() ? d.phase_times_s[k + 1] + d.marker_time_offset_s : t_end;
    if (std::isfinite(a) && std::isfinite(b) && b > a)
      plot->AddBand(a, b, "phase " + std::to_string(k), k % 2 ? "#E69F00" : "#56B4E9");
  }
}

std::string MarkerErrorFigure(const ReportData& d) {
  const MarkerSeries& s = d.series;
  SvgPlot plot("fig-marker-error-time", "time (s, marker file clock)", "marker error (mm)", 1100, 380);
  const double t_end = s.time_s.empty() ? 1.0 : s.time_s.back();
  AddPhaseBands(&plot, d, t_end);
  for (Eigen::Index c = 0; c < s.error_m.cols(); ++c) {
    std::vector<double> e(static_cast<size_t>(s.error_m.rows()));
    for (Eigen::Index r = 0; r < s.error_m.rows(); ++r) e[static_cast<size_t>(r)] = 1e3 * s.error_m(r, c);
    plot.AddLine(s.time_s, e, s.error_m.cols() <= 10 ? s.labels[static_cast<size_t>(c)] : std::string(),
                 kColours[c % 8]);
  }
  if (!s.registered_rms_m.empty()) {
    std::vector<double> mm;
    for (double v : s.registered_rms_m) mm.push_back(1e3 * v);
    plot.AddLine(s.registered_rms_time_s, mm, "registered (tracked) RMS", "#000000", true);
  }
  if (s.time_s.empty()) plot.SetXRange(0, 1);
  std::ostringstream h;
  h << "<figure>" << plot.Render() << "<figcaption>Distance between each measured marker and its point on the "
    << "calibrated model over the breath, one line per marker (" << s.labels.size()
    << " markers); shaded: the MRI phases.</figcaption></figure>\n";
  return h.str();
}

// The measured dome of each phase seen from above (x right, y anterior),
// triangles coloured by the mean distance of their corners to the simulated
// surface; one shared colour scale.
std::string SurfaceFigure(const ReportData& d) {
  const int panel = 250, gap = 12, bar = 110;
  const size_t n = d.phase_surfaces.size();
  const int width = std::max<int>(400, static_cast<int>(n) * (panel + gap) + bar + 20), height = panel + 60;
  double lo = 0, hi = 0;
  for (const auto& ps : d.phase_surfaces)
    for (double v : ps.distance_m)
      if (std::isfinite(v)) hi = std::max(hi, 1e3 * v);
  if (hi <= lo) hi = lo + 1;
  std::ostringstream h;
  h << "<figure><svg id=\"fig-surface-distance\" class=\"figure\" xmlns=\"http://www.w3.org/2000/svg\" width=\""
    << width << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " " << height
    << "\" font-family=\"sans-serif\" font-size=\"12\"><rect width=\"" << width << "\" height=\"" << height
    << "\" fill=\"#ffffff\"/>\n";
  for (size_t k = 0; k < n; ++k) {
    const PhaseSurface& ps = d.phase_surfaces[k];
    const Eigen::MatrixX3d& V = ps.measured.V;
    if (V.rows() == 0) continue;
    const Eigen::RowVector3d mn = V.colwise().minCoeff(), mx = V.colwise().maxCoeff();
    const double span = std::max({mx.x() - mn.x(), mx.y() - mn.y(), 1e-9});
    const double ox = 10 + k * (panel + gap), oy = 30;
    auto X = [&](double x) { return ox + 5 + (x - mn.x()) / span * (panel - 10); };
    auto Y = [&](double y) { return oy + panel - 5 - (y - mn.y()) / span * (panel - 10); };
    h << "<g class=\"phase-map\" data-phase=\"" << ps.phase << "\"><text x=\"" << ox + panel / 2 << "\" y=\"18\" "
      << "text-anchor=\"middle\">phase " << ps.phase << " (t = " << FormatNumber(ps.time_s, 3) << " s)</text>\n";
    // Painter's order: lowest triangles first, so the view from above is right.
    std::vector<Eigen::Index> order(static_cast<size_t>(ps.measured.F.rows()));
    std::iota(order.begin(), order.end(), 0);
    auto zc = [&](Eigen::Index f) {
      return V(ps.measured.F(f, 0), 2) + V(ps.measured.F(f, 1), 2) + V(ps.measured.F(f, 2), 2);
    };
    std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return zc(a) < zc(b); });
    for (Eigen::Index f : order) {
      double e = 0;
      char pts[160];
      std::string poly;
      for (int c = 0; c < 3; ++c) {
        const int v = ps.measured.F(f, c);
        e += ps.distance_m[static_cast<size_t>(v)] / 3.0;
        std::snprintf(pts, sizeof pts, "%s%.1f,%.1f", c ? " " : "", X(V(v, 0)), Y(V(v, 1)));
        poly += pts;
      }
      const std::string colour = ColourMap((1e3 * e - lo) / (hi - lo));
      h << "<polygon points=\"" << poly << "\" fill=\"" << colour << "\" stroke=\"" << colour
        << "\" stroke-width=\"0.3\"/>";
    }
    h << "</g>\n";
  }
  h << ColourBarSvg(lo, hi, "distance (mm)", width - bar + 10, 40, 18, panel - 30);
  if (n == 0)
    h << "<text x=\"20\" y=\"60\">no simulated diaphragm with a measured dome in this run</text>";
  h << "</svg><figcaption>The measured diaphragm dome of each MRI phase, seen from above (x right, y anterior, "
       "subject frame), coloured by its distance to the calibrated model's diaphragm at that phase.</figcaption>"
       "</figure>\n";
  return h.str();
}

std::string LoopFigure(const ReportData& d) {
  const LoopData& L = d.loop;
  SvgPlot plot("fig-vp-loop", "pressure (Pa)", "volume (mL)", 720, 420);
  auto ml = [](const std::vector<double>& v) {
    std::vector<double> o;
    for (double x : v) o.push_back(1e6 * x);
    return o;
  };
  if (!L.measured_volume_m3.empty())
    plot.AddScatter(L.measured_pressure_Pa, ml(L.measured_volume_m3), "measured", kColours[0], 2.5, true);
  if (!L.simulated_volume_m3.empty())
    plot.AddLine(L.simulated_pressure_Pa, ml(L.simulated_volume_m3), "simulated (calibrated)", kColours[1]);
  std::ostringstream h;
  h << "<figure>" << plot.Render() << "<figcaption>The volume/pressure loop: measured ("
    << EscapeXml(L.volume_column) << " against " << EscapeXml(L.pressure_column) << ") and simulated ("
    << EscapeXml(L.simulated_volume_column) << " against " << EscapeXml(L.simulated_pressure_column)
    << ").</figcaption></figure>\n";
  return h.str();
}

std::string ParameterFigure(const ReportData& d) {
  bool any_truth = false;
  for (const auto& p : d.parameters) any_truth = any_truth || std::isfinite(p.truth);
  const int height = std::max(160, 60 + 40 * static_cast<int>(d.parameters.size()));
  SvgPlot plot("fig-parameters", any_truth ? "value / truth (value / estimate where no truth)" : "value / estimate",
               "", 720, height);
  std::vector<std::string> names;
  std::vector<double> x, y, tx, ty;
  for (size_t i = 0; i < d.parameters.size(); ++i) {
    const ParameterRow& p = d.parameters[i];
    const double ref = std::isfinite(p.truth) && p.truth != 0 ? p.truth : p.value;
    const double yi = static_cast<double>(d.parameters.size() - 1 - i);
    names.insert(names.begin(), p.name);
    if (ref == 0 || !std::isfinite(ref)) continue;
    x.push_back(p.value / ref);
    y.push_back(yi);
    if (std::isfinite(p.ci95_lo)) plot.AddHorizontalErrorBar(yi, p.ci95_lo / ref, p.ci95_hi / ref, kColours[0]);
    if (std::isfinite(p.truth)) tx.push_back(p.truth / ref), ty.push_back(yi);
  }
  plot.SetYCategories(names);
  plot.AddVerticalLine(1.0, "#666666");
  plot.AddScatter(x, y, "estimate (95% interval)", kColours[0], 4.5);
  if (!tx.empty()) plot.AddScatter(tx, ty, "truth", kColours[1], 6, true);
  std::ostringstream h;
  h << "<figure>" << plot.Render()
    << "<figcaption>Each parameter's estimate with its 95% interval, relative to the truth where the run has one "
       "(a demo), else to the estimate.</figcaption></figure>\n";
  return h.str();
}

}  // namespace

std::string ReportHtml(const ReportData& d) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
    << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
    << "<link rel=\"icon\" href=\"data:,\">"  // no favicon fetch
    << "<title>" << EscapeXml(d.title) << "</title><style>" << kStyle << "</style></head><body>\n";
  h << "<h1>" << EscapeXml(d.title) << "</h1>\n";
  h << "<table id=\"table-summary\"><tr><th>subject</th><td>" << EscapeXml(d.subject_id) << "</td></tr>"
    << "<tr><th>run status</th><td class=\"" << (d.status == "completed" ? "good" : "bad") << "\">"
    << EscapeXml(d.status) << "</td></tr><tr><th>run directory</th><td>" << EscapeXml(d.run_dir) << "</td></tr>"
    << "<tr><th>clock</th><td>" << EscapeXml(d.clock_method.empty() ? "(not stated)" : d.clock_method)
    << "; marker time = simulation time + " << FormatNumber(d.marker_time_offset_s) << " s</td></tr>"
    << "<tr><th>warnings</th><td>" << d.warnings.size() << "</td></tr></table>\n";

  // ---- geometric errors
  h << "<h2 id=\"errors\">Geometric errors</h2>\n<p class=\"note\">Distances between measured markers and their "
       "points on the model: <b>generic</b> = the generic model under the registration's similarity, "
       "<b>registered</b> = after the registration, both at the registered (reference) frame; <b>calibrated</b> = "
       "the fitted scene simulated over the breath, every marker frame pooled. p95 = 95th percentile (nearest "
       "rank). A dash: not available in this run.</p>\n";
  h << StatesTable("table-markers", "markers", {{"all markers", &d.markers}});
  {
    std::vector<std::pair<std::string, const StateErrors*>> rows;
    for (const auto& r : d.per_region) rows.emplace_back(r.region, &r.errors);
    h << "<h3>Per region</h3>\n" << StatesTable("table-regions", "region", rows);
  }
  {
    std::vector<std::pair<std::string, const StateErrors*>> rows;
    std::vector<std::string> names;
    for (const auto& m : d.per_marker) names.push_back(m.label + (m.region.empty() ? "" : " (" + m.region + ")"));
    for (size_t i = 0; i < d.per_marker.size(); ++i) rows.emplace_back(names[i], &d.per_marker[i].errors);
    h << "<h3>Per marker</h3>\n" << StatesTable("table-per-marker", "marker (region)", rows);
  }
  h << "<h3>Marker error over time</h3>\n" << MarkerErrorFigure(d);

  // ---- surfaces
  h << "<h2 id=\"surfaces\">Diaphragm surface distance per phase</h2>\n<p class=\"note\">Distance from each vertex "
       "of the measured (MRI) dome to the model's diaphragm surface; Hausdorff = the larger of both directions' "
       "maxima (the model side by its vertices).</p>\n";
  h << "<table id=\"table-surfaces\"><tr><th>phase</th><th>time (s)</th><th>model</th><th>mean (mm)</th>"
       "<th>RMS (mm)</th><th>max (mm)</th><th>p95 (mm)</th><th>Hausdorff (mm)</th></tr>\n";
  for (const auto& s : d.surfaces)
    h << "<tr>" << Td(std::to_string(s.phase), "num") << Td(FormatNumber(s.time_s, 3), "num") << Td(s.state)
      << Td(Mm(s.stats.mean_m), "num") << Td(Mm(s.stats.rms_m), "num") << Td(Mm(s.stats.max_m), "num")
      << Td(Mm(s.stats.p95_m), "num") << Td(Mm(s.hausdorff_m), "num") << "</tr>\n";
  h << "</table>\n" << SurfaceFigure(d);

  // ---- loop
  const LoopData& L = d.loop;
  h << "<h2 id=\"loop\">Volume/pressure loop</h2>\n";
  h << "<table id=\"table-loop\"><tr><th>quantity</th><th>measured</th><th>simulated</th></tr>"
    << "<tr><td>hysteresis area (J = Pa m\u00b3)</td>" << Td(FormatNumber(L.hysteresis_area_measured_J), "num")
    << Td(FormatNumber(L.hysteresis_area_simulated_J), "num") << "</tr>"
    << "<tr><td>compliance dV/dP at mid-volume (mL/Pa)</td>"
    << Td(FormatNumber(1e6 * L.compliance_measured_m3_per_Pa), "num")
    << Td(FormatNumber(1e6 * L.compliance_m3_per_Pa), "num") << "</tr>"
    << "<tr><td>tidal volume (mL)</td>" << Td(FormatNumber(1e6 * L.tidal_volume_measured_m3), "num")
    << Td(FormatNumber(1e6 * L.tidal_volume_m3), "num") << "</tr>"
    << "<tr><td>R\u00b2 of the simulated volume at the measured times</td><td></td>"
    << Td(FormatNumber(L.r_squared), "num") << "</tr></table>\n"
    << LoopFigure(d);

  // ---- parameters
  h << "<h2 id=\"parameters\">Parameters</h2>\n<table id=\"table-parameters\"><tr><th>name</th><th>value</th>"
       "<th>standard error</th><th>95% interval</th><th>bounds</th><th>identifiable</th><th>at bound</th>"
       "<th>truth</th><th>error vs truth</th></tr>\n";
  for (const auto& p : d.parameters) {
    const double rel = std::isfinite(p.truth) && p.truth != 0 ? (p.value - p.truth) / p.truth : kNaN;
    h << "<tr>" << Td(EscapeXml(p.name)) << Td(FormatNumber(p.value, 5), "num")
      << Td(FormatNumber(p.standard_error, 3), "num")
      << Td(std::isfinite(p.ci95_lo) ? "[" + FormatNumber(p.ci95_lo) + ", " + FormatNumber(p.ci95_hi) + "]"
                                     : std::string("\u2013"),
            "num")
      << Td("[" + FormatNumber(p.lower) + ", " + FormatNumber(p.upper) + "]", "num")
      << Td(p.identifiable ? "yes" : "no", p.identifiable ? "good" : "bad")
      << Td(p.at_bound ? "yes" : "no", p.at_bound ? "bad" : nullptr) << Td(FormatNumber(p.truth, 5), "num")
      << Td(std::isfinite(rel) ? FormatNumber(100 * rel, 3) + " %" : std::string("\u2013"), "num") << "</tr>\n";
  }
  h << "</table>\n" << ParameterFigure(d);

  // ---- provenance, timings, warnings
  h << "<h2 id=\"provenance\">Provenance and timings</h2>\n<table id=\"table-stages\"><tr><th>stage</th>"
       "<th>status</th><th>wall time (s)</th><th>message</th></tr>\n";
  for (const auto& s : d.stages)
    h << "<tr>" << Td(EscapeXml(s.name)) << Td(EscapeXml(s.status), s.status == "failed" ? "bad" : nullptr)
      << Td(FormatNumber(s.wall_time_s, 3), "num") << Td(EscapeXml(s.message)) << "</tr>\n";
  h << "</table>\n<table id=\"table-provenance\"><tr><th>key</th><th>value</th></tr>\n";
  for (const auto& [k, v] : d.provenance) h << "<tr>" << Td(EscapeXml(k)) << Td(EscapeXml(v)) << "</tr>\n";
  h << "</table>\n<table id=\"table-inputs\"><tr><th>input</th><th>SHA-256</th><th>size (bytes)</th></tr>\n";
  for (const auto& in : d.inputs)
    h << "<tr>" << Td(EscapeXml(in.path)) << Td("<code>" + EscapeXml(in.sha256) + "</code>")
      << Td(FormatNumber(in.size_bytes, 12), "num") << "</tr>\n";
  h << "</table>\n<h2>Warnings</h2>\n<ul id=\"warnings\">\n";
  for (const auto& w : d.warnings) h << "<li>" << EscapeXml(w) << "</li>\n";
  if (d.warnings.empty()) h << "<li class=\"none\">none</li>\n";
  h << "</ul>\n</body></html>\n";
  return h.str();
}

}  // namespace respira::report
