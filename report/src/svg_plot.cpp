// Inline SVG figures (see svg_plot.h).
#include "svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace respira::report {

const char* const kColours[8] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                 "#E69F00", "#56B4E9", "#F0E442", "#000000"};

std::string ColourMap(double u) {
  // Viridis at 5 stops, linearly interpolated.
  static const double stops[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  if (!std::isfinite(u)) return "#bbbbbb";
  u = std::clamp(u, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(u));
  const double w = u - i;
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(std::lround((1 - w) * stops[i][0] + w * stops[i + 1][0])),
                static_cast<int>(std::lround((1 - w) * stops[i][1] + w * stops[i + 1][1])),
                static_cast<int>(std::lround((1 - w) * stops[i][2] + w * stops[i + 1][2])));
  return buf;
}

std::string FormatNumber(double v, int significant) {
  if (!std::isfinite(v)) return "\u2013";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", significant, v);
  return buf;
}

std::string EscapeXml(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(std::isfinite(lo) && std::isfinite(hi)) || hi <= lo) return ticks;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step)
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  return ticks;
}

SvgPlot::SvgPlot(std::string id, std::string x_label, std::string y_label, int width, int height)
    : id_(std::move(id)), x_label_(std::move(x_label)), y_label_(std::move(y_label)), width_(width), height_(height) {}

void SvgPlot::AddLine(const std::vector<double>& x, const std::vector<double>& y, const std::string& label,
                      const std::string& colour, bool dashed) {
  series_.push_back({x, y, label, colour, true, dashed, false, 0});
}

void SvgPlot::AddScatter(const std::vector<double>& x, const std::vector<double>& y, const std::string& label,
                         const std::string& colour, double radius_px, bool hollow) {
  series_.push_back({x, y, label, colour, false, false, hollow, radius_px});
}

void SvgPlot::AddHorizontalErrorBar(double y, double x_lo, double x_hi, const std::string& colour) {
  bars_.push_back({y, x_lo, x_hi, colour});
}

void SvgPlot::AddBand(double x0, double x1, const std::string& label, const std::string& colour) {
  bands_.push_back({x0, x1, label, colour});
}

void SvgPlot::AddVerticalLine(double x, const std::string& colour, bool /*dashed*/) { vlines_.emplace_back(x, colour); }

std::string SvgPlot::Render() const {
  // Data ranges.
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto grow_x = [&](double v) {
    if (std::isfinite(v)) x0 = std::min(x0, v), x1 = std::max(x1, v);
  };
  auto grow_y = [&](double v) {
    if (std::isfinite(v)) y0 = std::min(y0, v), y1 = std::max(y1, v);
  };
  for (const auto& s : series_)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) grow_x(s.x[i]), grow_y(s.y[i]);
  for (const auto& b : bars_) grow_x(b.lo), grow_x(b.hi), grow_y(b.y);
  for (const auto& v : vlines_) grow_x(v.first);
  if (!std::isfinite(x0)) x0 = 0, x1 = 1;
  if (!std::isfinite(y0)) y0 = 0, y1 = 1;
  if (x1 - x0 <= 0) x0 -= 0.5 * (std::abs(x0) + 1), x1 += 0.5 * (std::abs(x1) + 1);
  if (y1 - y0 <= 0) y0 -= 0.5 * (std::abs(y0) + 1e-3), y1 += 0.5 * (std::abs(y1) + 1e-3);
  const double px = 0.05 * (x1 - x0), py = 0.05 * (y1 - y0);
  x0 -= px, x1 += px, y0 -= py, y1 += py;
  if (!y_categories_.empty()) y0 = -0.7, y1 = static_cast<double>(y_categories_.size()) - 0.3;
  if (x_fixed_.size() == 2) x0 = x_fixed_[0], x1 = x_fixed_[1];
  if (y_fixed_.size() == 2) y0 = y_fixed_[0], y1 = y_fixed_[1];

  const double left = y_categories_.empty() ? 78 : 170, right = 20, top = 28, bottom = 52;
  const double w = width_ - left - right, h = height_ - top - bottom;
  auto X = [&](double v) { return left + (v - x0) / (x1 - x0) * w; };
  auto Y = [&](double v) { return top + (1.0 - (v - y0) / (y1 - y0)) * h; };
  auto num = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", v);
    return std::string(b);
  };

  std::ostringstream o;
  o << "<svg id=\"" << EscapeXml(id_) << "\" class=\"figure\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width_
    << "\" height=\"" << height_ << "\" viewBox=\"0 0 " << width_ << " " << height_
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  o << "<rect x=\"0\" y=\"0\" width=\"" << width_ << "\" height=\"" << height_ << "\" fill=\"#ffffff\"/>\n";
  o << "<defs><clipPath id=\"" << EscapeXml(id_) << "-clip\"><rect x=\"" << num(left) << "\" y=\"" << num(top)
    << "\" width=\"" << num(w) << "\" height=\"" << num(h) << "\"/></clipPath></defs>\n";
  // Shaded phases.
  for (const auto& b : bands_) {
    const double a = std::clamp(X(b.x0), left, left + w), c = std::clamp(X(b.x1), left, left + w);
    o << "<g class=\"band\"><rect x=\"" << num(a) << "\" y=\"" << num(top) << "\" width=\"" << num(std::max(0.0, c - a))
      << "\" height=\"" << num(h) << "\" fill=\"" << b.colour << "\" fill-opacity=\"0.15\"/>"
      << "<text x=\"" << num(0.5 * (a + c)) << "\" y=\"" << num(top + 12) << "\" text-anchor=\"middle\" fill=\"#444\">"
      << EscapeXml(b.label) << "</text></g>\n";
  }
  // Axes, grid and ticks.
  o << "<g class=\"axes\" stroke=\"#000\" stroke-width=\"1\">"
    << "<line x1=\"" << num(left) << "\" y1=\"" << num(top + h) << "\" x2=\"" << num(left + w) << "\" y2=\""
    << num(top + h) << "\"/><line x1=\"" << num(left) << "\" y1=\"" << num(top) << "\" x2=\"" << num(left)
    << "\" y2=\"" << num(top + h) << "\"/></g>\n";
  for (double t : NiceTicks(x0, x1)) {
    o << "<line x1=\"" << num(X(t)) << "\" y1=\"" << num(top) << "\" x2=\"" << num(X(t)) << "\" y2=\"" << num(top + h)
      << "\" stroke=\"#e4e4e4\"/><line x1=\"" << num(X(t)) << "\" y1=\"" << num(top + h) << "\" x2=\"" << num(X(t))
      << "\" y2=\"" << num(top + h + 5) << "\" stroke=\"#000\"/><text x=\"" << num(X(t)) << "\" y=\""
      << num(top + h + 18) << "\" text-anchor=\"middle\">" << FormatNumber(t) << "</text>\n";
  }
  if (y_categories_.empty()) {
    for (double t : NiceTicks(y0, y1)) {
      o << "<line x1=\"" << num(left) << "\" y1=\"" << num(Y(t)) << "\" x2=\"" << num(left + w) << "\" y2=\""
        << num(Y(t)) << "\" stroke=\"#e4e4e4\"/><line x1=\"" << num(left - 5) << "\" y1=\"" << num(Y(t))
        << "\" x2=\"" << num(left) << "\" y2=\"" << num(Y(t)) << "\" stroke=\"#000\"/><text x=\"" << num(left - 8)
        << "\" y=\"" << num(Y(t) + 4) << "\" text-anchor=\"end\">" << FormatNumber(t) << "</text>\n";
    }
  } else {
    for (size_t i = 0; i < y_categories_.size(); ++i)
      o << "<text x=\"" << num(left - 8) << "\" y=\"" << num(Y(static_cast<double>(i)) + 4)
        << "\" text-anchor=\"end\">" << EscapeXml(y_categories_[i]) << "</text>\n";
  }
  o << "<text class=\"x-label\" x=\"" << num(left + 0.5 * w) << "\" y=\"" << height_ - 10
    << "\" text-anchor=\"middle\">" << EscapeXml(x_label_) << "</text>\n";
  o << "<text class=\"y-label\" transform=\"translate(16," << num(top + 0.5 * h)
    << ") rotate(-90)\" text-anchor=\"middle\">" << EscapeXml(y_label_) << "</text>\n";
  // Data.
  o << "<g clip-path=\"url(#" << EscapeXml(id_) << "-clip)\">\n";
  for (const auto& v : vlines_)
    o << "<line class=\"reference\" x1=\"" << num(X(v.first)) << "\" y1=\"" << num(top) << "\" x2=\""
      << num(X(v.first)) << "\" y2=\"" << num(top + h) << "\" stroke=\"" << v.second
      << "\" stroke-dasharray=\"4 3\"/>\n";
  for (const auto& b : bars_)
    if (std::isfinite(b.lo) && std::isfinite(b.hi))
      o << "<g class=\"errorbar\" stroke=\"" << b.colour << "\" stroke-width=\"2\"><line x1=\"" << num(X(b.lo))
        << "\" y1=\"" << num(Y(b.y)) << "\" x2=\"" << num(X(b.hi)) << "\" y2=\"" << num(Y(b.y)) << "\"/><line x1=\""
        << num(X(b.lo)) << "\" y1=\"" << num(Y(b.y) - 6) << "\" x2=\"" << num(X(b.lo)) << "\" y2=\""
        << num(Y(b.y) + 6) << "\"/><line x1=\"" << num(X(b.hi)) << "\" y1=\"" << num(Y(b.y) - 6) << "\" x2=\""
        << num(X(b.hi)) << "\" y2=\"" << num(Y(b.y) + 6) << "\"/></g>\n";
  for (const auto& s : series_) {
    const size_t n = std::min(s.x.size(), s.y.size());
    if (s.line) {
      // A gap (NaN) breaks the line.
      o << "<path class=\"series\" fill=\"none\" stroke=\"" << s.colour << "\" stroke-width=\"1.6\""
        << (s.dashed ? " stroke-dasharray=\"6 4\"" : "") << " d=\"";
      bool pen = false;
      for (size_t i = 0; i < n; ++i) {
        if (!(std::isfinite(s.x[i]) && std::isfinite(s.y[i]))) {
          pen = false;
          continue;
        }
        o << (pen ? "L" : "M") << num(X(s.x[i])) << " " << num(Y(s.y[i])) << " ";
        pen = true;
      }
      o << "\"><title>" << EscapeXml(s.label) << "</title></path>\n";
    } else {
      o << "<g class=\"series\" fill=\"" << (s.hollow ? "#ffffff" : s.colour) << "\" stroke=\"" << s.colour
        << "\"><title>" << EscapeXml(s.label) << "</title>";
      for (size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          o << "<circle cx=\"" << num(X(s.x[i])) << "\" cy=\"" << num(Y(s.y[i])) << "\" r=\"" << num(s.radius)
            << "\"/>";
      o << "</g>\n";
    }
  }
  o << "</g>\n";
  // Legend (top right), at most 12 entries.
  std::vector<const Series*> named;
  for (const auto& s : series_)
    if (!s.label.empty()) named.push_back(&s);
  if (!named.empty() && named.size() <= 12) {
    const double lx = left + w - 150, ly = top + 8;
    o << "<g class=\"legend\"><rect x=\"" << num(lx - 6) << "\" y=\"" << num(ly - 4) << "\" width=\"152\" height=\""
      << num(16.0 * named.size() + 6) << "\" fill=\"#ffffff\" fill-opacity=\"0.85\" stroke=\"#ccc\"/>";
    for (size_t i = 0; i < named.size(); ++i) {
      const double yy = ly + 16.0 * i + 8;
      if (named[i]->line)
        o << "<line x1=\"" << num(lx) << "\" y1=\"" << num(yy) << "\" x2=\"" << num(lx + 18) << "\" y2=\"" << num(yy)
          << "\" stroke=\"" << named[i]->colour << "\" stroke-width=\"2\""
          << (named[i]->dashed ? " stroke-dasharray=\"6 4\"" : "") << "/>";
      else
        o << "<circle cx=\"" << num(lx + 9) << "\" cy=\"" << num(yy) << "\" r=\"4\" fill=\""
          << (named[i]->hollow ? "#ffffff" : named[i]->colour) << "\" stroke=\"" << named[i]->colour << "\"/>";
      o << "<text x=\"" << num(lx + 24) << "\" y=\"" << num(yy + 4) << "\">" << EscapeXml(named[i]->label)
        << "</text>";
    }
    o << "</g>\n";
  }
  o << "</svg>\n";
  return o.str();
}

std::string ColourBarSvg(double lo, double hi, const std::string& label, double x, double y, double width,
                         double height) {
  std::ostringstream o;
  o << "<g class=\"colourbar\">";
  const int steps = 32;
  for (int i = 0; i < steps; ++i) {
    const double u = (i + 0.5) / steps;
    char buf[160];
    std::snprintf(buf, sizeof buf, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.2f\" fill=\"%s\"/>", x,
                  y + height * (1.0 - (i + 1.0) / steps), width, height / steps + 0.5, ColourMap(u).c_str());
    o << buf;
  }
  char buf[200];
  std::snprintf(buf, sizeof buf, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"#000\"/>",
                x, y, width, height);
  o << buf;
  if (std::isfinite(lo) && std::isfinite(hi) && hi > lo) {
    for (double t : NiceTicks(lo, hi, 5)) {
      const double yy = y + height * (1.0 - (t - lo) / (hi - lo));
      std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\">%s</text>", x + width + 4, yy + 4,
                    FormatNumber(t).c_str());
      o << buf;
    }
  }
  std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\">", x - 4, y - 8);
  o << buf << EscapeXml(label) << "</text></g>\n";
  return o.str();
}

}  // namespace respira::report
