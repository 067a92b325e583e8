#pragma once
// The inline SVG charts of the HTML reports, drawn by fairmesh itself (no script, no
// external resource): overlaid histograms and horizontal bar charts. Every element
// that shows a number carries it as a data- attribute (data-count, data-seconds), so
// that a test reads back what a chart shows.

#include <string>
#include <string_view>
#include <vector>

#include "fairmesh/geometry/metrics.hpp"

namespace fairmesh::cli {

/// `text` with & < > " ' replaced by character references: safe as HTML/XML text
/// and inside a quoted attribute.
std::string escape_xml(std::string_view text);

/// One histogram of an overlaid chart.
struct ChartSeries {
  std::string key;    ///< data-series of its bars ("a", "b", "a_to_b", ...)
  std::string label;  ///< legend text
  std::string color;  ///< CSS colour of its bars and legend swatch, e.g. "#1f77b4"
  const Histogram* histogram = nullptr;
};

/// An <svg class="histogram"> with the series' bins overlaid (translucent bars of a
/// common linear count axis), x ticks at the bins' ends and middle, and a legend
/// with each series' counted, out-of-range and skipped values. `attributes` is
/// added to the <svg> element as is (e.g. data-distribution="..." data-mesh="0").
/// The series must share their bins (same lo, hi, bin count).
std::string histogram_svg(const std::string& axis, const std::vector<ChartSeries>& series,
                          const std::string& attributes);

/// One bar of a bar chart.
struct ChartBar {
  std::string label;
  double seconds = 0;
};

/// An <svg class="timings"> of horizontal bars, one per entry, labelled with the
/// label and the value in seconds (data-seconds on each bar).
std::string timing_bars_svg(const std::vector<ChartBar>& bars);

}  // namespace fairmesh::cli
