// A detector.segment palette calibrated from rendered training episodes (issue 18, item 6) instead of
// copied from the simulator's catalogue: each class's colours, colour shares and size come from what the
// camera saw of its labelled instances. Only the class list is given (names, top kinds, articulated parts
// and how many colours each class has): the labels of the training data, not its appearance.
#pragma once

#include "episodes.hpp"
#include "segment.hpp"

#include <map>
#include <string>
#include <vector>

namespace sgflow::tools {

struct PaletteCalibration {
  int min_pixels = 150;       // an instance seen with fewer pixels in a frame is not used
  int samples_per_view = 400; // colour samples kept per instance and frame (evenly spread)
  int min_views = 3;          // a class seen in fewer frames is left out of the palette
};

/// What was measured of one class.
struct ClassObservations {
  std::vector<Eigen::Vector3f> colours;  // lit pixels (peak channel >= 30 of 255), linear 0..1
  std::vector<double> heights, e1, e2;   // per sweep and instance at rest: height and principal extents of its fused points
  int views = 0;
};

/// One sweep's base-frame points per instance at rest, fused over its views (a large object is seen
/// whole by no single view).
struct SweepPoints {
  std::map<std::string, std::pair<std::string, std::vector<Eigen::Vector3d>>> of;  // instance -> (class, points)
};

/// Accumulates the labelled instances of one frame: colours into `into`, points into `sweep`. `label_of`
/// maps an instance name to its class; instances that `at_rest` marks false (an articulated part not at
/// rest: a door standing open is not the class's footprint) give colours but no points.
void observe_frame(const msg::RgbdFrame& frame, const std::map<std::string, std::string>& label_of, const std::map<std::string, bool>& at_rest,
                   const PaletteCalibration& options, std::map<std::string, ClassObservations>& into, SweepPoints& sweep);

/// The sizes of the sweep's instances from their fused points (2nd to 98th percentiles: height above
/// the table, or above the instance's own bottom when it does not reach the table, and the principal
/// horizontal extents), into their classes.
void finish_sweep(const SweepPoints& sweep, std::map<std::string, ClassObservations>& into);

/// The palette: for each class of `classes` with enough observations, its colours (k-means over the
/// samples with k the class list's colour count, k-means++ seeded from `seed`; each centre scaled so that
/// the detector's brightness model, 0.93 x the colour's largest channel, matches the 90th percentile of
/// its samples' peak), its colour shares where the class list gives a mix, and its size (the 90th
/// percentile of the principal horizontal extents, the median height). `left_out` lists the classes with
/// too few observations.
detector::Palette calibrate_palette(const detector::Palette& classes, const std::map<std::string, ClassObservations>& seen,
                                    const PaletteCalibration& options, std::uint64_t seed, std::vector<std::string>* left_out = nullptr);

/// The palette as a file detector::Palette::load reads, with `header` as its comment lines.
std::string palette_yaml(const detector::Palette& palette, const std::string& header);

}  // namespace sgflow::tools
