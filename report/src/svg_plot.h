#pragma once
// A small plotting helper for the report's inline SVG figures: one x-y panel
// with axes (ticks at 1-2-5 steps, labels with units), lines, scatter points,
// error bars, shaded x-intervals and a legend; and a colour bar. No external
// resources: the output is an <svg> element to paste into the page.
//
//   SvgPlot plot("fig-loop", "pressure (Pa)", "volume (mL)");
//   plot.AddLine(p, v, "measured", kColours[0]);
//   std::string svg = plot.Render();
#include <string>
#include <vector>

namespace respira::report {

// A qualitative palette (Okabe-Ito, readable by colour-blind readers).
extern const char* const kColours[8];

// Viridis-like colour (#rrggbb) of u in [0, 1] (clamped).
std::string ColourMap(double u);

class SvgPlot {
 public:
  SvgPlot(std::string id, std::string x_label, std::string y_label, int width = 720, int height = 360);

  void AddLine(const std::vector<double>& x, const std::vector<double>& y, const std::string& label,
               const std::string& colour, bool dashed = false);
  void AddScatter(const std::vector<double>& x, const std::vector<double>& y, const std::string& label,
                  const std::string& colour, double radius_px = 3.5, bool hollow = false);
  // Horizontal error bar at height y from x_lo to x_hi (the parameter intervals).
  void AddHorizontalErrorBar(double y, double x_lo, double x_hi, const std::string& colour);
  // A shaded x-interval (a phase of the breath), labelled at its top.
  void AddBand(double x0, double x1, const std::string& label, const std::string& colour);
  // Category labels on the y axis (label i at y = i) instead of numbers.
  void SetYCategories(std::vector<std::string> names) { y_categories_ = std::move(names); }
  // Fixed ranges (otherwise from the data, padded by 5%).
  void SetXRange(double lo, double hi) { x_fixed_ = {lo, hi}; }
  void SetYRange(double lo, double hi) { y_fixed_ = {lo, hi}; }
  // A vertical reference line at x (e.g. "truth / estimate = 1").
  void AddVerticalLine(double x, const std::string& colour, bool dashed = true);

  std::string Render() const;

 private:
  struct Series {
    std::vector<double> x, y;
    std::string label, colour;
    bool line = true, dashed = false, hollow = false;
    double radius = 3.5;
  };
  struct Bar {
    double y, lo, hi;
    std::string colour;
  };
  struct Band {
    double x0, x1;
    std::string label, colour;
  };
  std::string id_, x_label_, y_label_;
  int width_, height_;
  std::vector<Series> series_;
  std::vector<Bar> bars_;
  std::vector<Band> bands_;
  std::vector<std::pair<double, std::string>> vlines_;
  std::vector<std::string> y_categories_;
  std::vector<double> x_fixed_, y_fixed_;
};

// Ticks at 1-2-5 steps covering [lo, hi] (about `target` of them).
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

// A vertical colour bar from lo to hi (label with unit), width x height px,
// as an SVG group placed at (x, y).
std::string ColourBarSvg(double lo, double hi, const std::string& label, double x, double y, double width,
                         double height);

// Number formatting for the page: 4 significant digits, "–" for NaN.
std::string FormatNumber(double v, int significant = 4);
// Text safe inside HTML / SVG.
std::string EscapeXml(const std::string& s);

}  // namespace respira::report
