#include "svg_chart.hpp"

#include <algorithm>
#include <cstdio>

#include "fairmesh/core/error.hpp"

namespace fairmesh::cli {

namespace {

// Chart geometry, in SVG user units (= CSS pixels at 100 %).
constexpr double width = 560, height = 250, left = 56, right = 16, top = 12, bottom = 96;
constexpr double plot_w = width - left - right, plot_h = height - top - bottom;

std::string num(double x, const char* f = "%.6g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string attr(const char* name, const std::string& value) {
  return std::string(" ") + name + "=\"" + escape_xml(value) + "\"";
}

std::string text_at(double x, double y, const std::string& anchor, const std::string& text) {
  return "<text" + attr("x", num(x, "%.1f")) + attr("y", num(y, "%.1f")) +
         attr("text-anchor", anchor) + ">" + escape_xml(text) + "</text>";
}

std::string line(double x1, double y1, double x2, double y2) {
  return "<line" + attr("x1", num(x1, "%.1f")) + attr("y1", num(y1, "%.1f")) +
         attr("x2", num(x2, "%.1f")) + attr("y2", num(y2, "%.1f")) + " stroke=\"#444\"/>";
}

std::size_t largest_count(const std::vector<ChartSeries>& series) {
  std::size_t m = 0;
  for (const auto& s : series)
    for (const std::size_t c : s.histogram->counts) m = std::max(m, c);
  return m;
}

void check_shared_bins(const std::vector<ChartSeries>& series) {
  if (series.empty()) throw InvalidArgument("histogram chart: no series");
  const Histogram& h0 = *series.front().histogram;
  for (const auto& s : series)
    if (s.histogram->counts.size() != h0.counts.size() || s.histogram->lo != h0.lo ||
        s.histogram->hi != h0.hi)
      throw InvalidArgument("histogram chart: series '" + s.key + "' has other bins");
}

// The bars of one series: a rect per bin (zero-height ones too, so that every
// bin's count is in the chart), each with a tooltip.
std::string series_bars(const ChartSeries& s, std::size_t max_count) {
  const Histogram& h = *s.histogram;
  const double bw = plot_w / static_cast<double>(h.counts.size());
  const double vw = (h.hi - h.lo) / static_cast<double>(h.counts.size());
  std::string out = "<g class=\"series\"" + attr("data-series", s.key) + attr("fill", s.color) +
                    " fill-opacity=\"0.55\">";
  for (std::size_t i = 0; i < h.counts.size(); ++i) {
    const double bh =
        max_count ? plot_h * static_cast<double>(h.counts[i]) / static_cast<double>(max_count) : 0;
    const double x = left + bw * static_cast<double>(i);
    out += "<rect class=\"bin\"" + attr("data-bin", std::to_string(i)) +
           attr("data-count", std::to_string(h.counts[i])) + attr("x", num(x, "%.2f")) +
           attr("y", num(top + plot_h - bh, "%.2f")) + attr("width", num(bw, "%.2f")) +
           attr("height", num(bh, "%.2f")) + "><title>" +
           escape_xml(s.label + ": [" + num(h.lo + vw * static_cast<double>(i)) + ", " +
                      num(h.lo + vw * static_cast<double>(i + 1)) +
                      "): " + std::to_string(h.counts[i])) +
           "</title></rect>";
  }
  return out + "</g>";
}

std::string axes(const Histogram& h, std::size_t max_count, const std::string& axis) {
  const double y0 = top + plot_h;
  std::string out = "<g class=\"axes\" font-size=\"11\" fill=\"#222\">";
  out += line(left, y0, left + plot_w, y0) + line(left, top, left, y0);
  for (int k = 0; k <= 2; ++k) {
    const double x = left + plot_w * k / 2.0;
    out +=
        line(x, y0, x, y0 + 4) + text_at(x, y0 + 16, "middle", num(h.lo + (h.hi - h.lo) * k / 2.0));
  }
  out += text_at(left - 4, y0 + 4, "end", "0") +
         text_at(left - 4, top + 10, "end", std::to_string(max_count));
  out += text_at(left + plot_w / 2, y0 + 32, "middle", axis);
  return out + "</g>";
}

std::string legend_entry(const ChartSeries& s, double y) {
  const Histogram& h = *s.histogram;
  std::string note = s.label + ": " + std::to_string(h.binned()) + " counted";
  if (h.below + h.above) note += ", " + std::to_string(h.below + h.above) + " outside the range";
  if (h.skipped) note += ", " + std::to_string(h.skipped) + " skipped";
  return "<rect class=\"swatch\"" + attr("x", num(left, "%.1f")) + attr("y", num(y - 10, "%.1f")) +
         " width=\"12\" height=\"12\"" + attr("fill", s.color) + "/>" +
         text_at(left + 18, y, "start", note);
}

// Width of the label column: about 7 units per character of the longest label at
// font size 12 (labels are mesh names and stage names, so widths vary a lot).
double label_width(const std::vector<ChartBar>& bars) {
  std::size_t chars = 0;
  for (const auto& b : bars) chars = std::max(chars, b.label.size());
  return std::clamp(7.0 * static_cast<double>(chars) + 12.0, 80.0, 600.0);
}

}  // namespace

std::string escape_xml(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string histogram_svg(const std::string& axis, const std::vector<ChartSeries>& series,
                          const std::string& attributes) {
  check_shared_bins(series);
  const std::size_t max_count = largest_count(series);
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"histogram\" " + attributes +
                    attr("width", num(width)) + attr("height", num(height)) +
                    attr("viewBox", "0 0 " + num(width) + " " + num(height)) + ">";
  for (const auto& s : series) out += series_bars(s, max_count);
  out += axes(*series.front().histogram, max_count, axis);
  out += "<g class=\"legend\" font-size=\"11\" fill=\"#222\">";
  double y = top + plot_h + 52;
  for (const auto& s : series) {
    out += legend_entry(s, y);
    y += 16;
  }
  return out + "</g></svg>";
}

std::string timing_bars_svg(const std::vector<ChartBar>& bars) {
  constexpr double bar_h = 18, gap = 6, bar_w = 300;
  const double label_w = label_width(bars);
  double longest = 0;
  for (const auto& b : bars) longest = std::max(longest, b.seconds);
  const double h = top + static_cast<double>(bars.size()) * (bar_h + gap) + top;
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"timings\"" +
                    attr("width", num(label_w + bar_w + 90)) + attr("height", num(h)) +
                    " font-size=\"12\" fill=\"#222\">";
  double y = top;
  for (const auto& b : bars) {
    const double w = longest > 0 ? bar_w * b.seconds / longest : 0;
    out += text_at(label_w - 6, y + 13, "end", b.label);
    out += "<rect class=\"bar\"" + attr("data-seconds", num(b.seconds, "%.9g")) +
           attr("x", num(label_w, "%.1f")) + attr("y", num(y, "%.1f")) +
           attr("width", num(w, "%.2f")) + attr("height", num(bar_h)) + " fill=\"#2ca02c\"/>";
    out += text_at(label_w + w + 6, y + 13, "start", num(b.seconds, "%.3g") + " s");
    y += bar_h + gap;
  }
  return out + "</svg>";
}

}  // namespace fairmesh::cli
