// detector.segment's algorithm: colour and depth segmentation of an RGB-D frame of a simulated world.
//
//  1. foreground: pixels with a valid depth whose base-frame point lies above the support plane
//     (z > plane_z + min_height);
//  2. regions: 4-connected components whose neighbours are continuous in depth (a jump larger than
//     depth_jump + depth_jump_rel * depth splits touching instances) and close in chromaticity;
//  3. small regions join the depth-continuous neighbour they share most boundary with;
//  4. adjacent regions whose colours are both colours of one multi-coloured class (a microwave's body and
//     door, an apple's two skins) merge when the union still fits that class's size;
//  5. each region is classified by the palette: the share of its pixels nearest each class colour against
//     the class's mix, their chromaticity distance (and brightness for grey classes), its observed 3D
//     extent against the class size, and how flat its top is.
#pragma once

#include <sgflow/msg/perception.hpp>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace sgflow::detector {

struct PaletteClass {
  enum class Top { kAny, kFlat, kRound };
  std::string name;
  std::vector<Eigen::Vector3f> colors;  // albedo, linear 0..1
  std::vector<double> mix;              // expected share of the surface in each colour (empty: any)
  Eigen::Vector3d size;                 // nominal full extents x, y, z (metres)
  Top top = Top::kAny;                  // flat top (boxes, cylinders) or round (balls, fruit)
  /// An articulated part (a door): full extents along its width, thickness and height, and the state
  /// the object is in when the part stands out of the body's footprint (resolve_parts, parts.hpp).
  struct Part {
    std::string name;
    Eigen::Vector3d size;
    std::string state;
  };
  std::vector<Part> parts;
};

struct Palette {
  std::string file;
  std::vector<PaletteClass> classes;
  /// Reads a palette file (YAML: `classes: [{name, colors: [[r,g,b], ...], mix: [share, ...], size: [x,y,z],
  /// top: flat|round, parts: [{name, size: [width, thickness, height], state}]}]`, mix, top and parts
  /// optional). Throws
  /// std::runtime_error naming the file, line and entry.
  static Palette load(const std::string& path);
  static Palette parse(const std::string& yaml, const std::string& file_name);
};

struct SegmentOptions {
  double plane_z = 0.0;          // the support plane (table top) in the base frame
  double min_height = 0.006;     // foreground starts this far above it
  double max_height = 1.0;
  double depth_jump = 0.008;     // metres: neighbours further apart in depth are not connected
  double depth_jump_rel = 0.012; // plus this fraction of the depth
  double chroma_threshold = 0.06;  // L1 distance of neighbouring pixels' chromaticity
  int min_region = 40;           // pixels: smaller regions join a neighbour
  int min_pixels = 60;           // pixels: smaller final segments are not reported
  double max_cost = 4.0;         // segments whose best class costs more are reported as unknown (dropped)
  double size_tolerance = 1.25;  // a merged region may exceed the class size by this factor
  // The workspace, [x_min, x_max, y_min, y_max] metres in the base frame: a segment whose points' mean
  // lies outside it (the floor or a wall beyond the table, seen at the image's edge) is not classified
  // (counted in SegmentResult::outside_workspace). Empty: everywhere.
  std::vector<double> workspace;
};

struct Segment {
  msg::Detection detection;
  std::vector<int> pixels;       // pixel indices (row-major)
  double cost = 0;               // classification cost of the chosen class
};

struct SegmentResult {
  std::vector<Segment> segments;  // classified, reported
  int unknown = 0;                // segments no class fitted
  int outside_workspace = 0;      // segments whose centre lies outside SegmentOptions::workspace
  int foreground_pixels = 0;
  int invalid_depth = 0;          // NaN, infinite or negative depth values (treated as no return)
};

/// The sensor clean-up before segmentation (detector.segment's `denoise`), for real depth cameras: each
/// colour channel through a 3x3 median (edge-preserving: RGB noise no longer breaks the chromaticity
/// test inside dark regions) and each depth pixel replaced by the median of the valid (positive, finite)
/// depths of its 5x5 window when at least `kMinValid` of them are valid, else no return. This fills
/// small holes (dropouts on dark surfaces, flying pixels at edges) and keeps depth steps sharp. Writes
/// into `out`'s rgb and depth (the rest of `out` is not touched).
void denoise_frame(const msg::RgbdFrame& in, msg::RgbdFrame& out);

namespace detail {
/// denoise_frame's depth filter on a w x h image: `vectorised` picks the SSE2 path (four pixels at a
/// time) or the scalar one; both must give the same output (the tests compare them).
void median5x5_depth(const std::vector<float>& in, std::vector<float>& out, int w, int h, bool vectorised);
}  // namespace detail

/// Levels the frame's camera pose on the support plane (detector.segment's `fit_plane`), for a camera
/// whose reported pose is off by a few millimetres and a degree: the plane near height `plane_z` is fitted
/// to the depth (least squares on a grid of pixels, three rounds with a shrinking band: 3 cm, 12 mm,
/// 6 mm), and the pose is moved by the rigid motion that takes the fitted plane onto z = plane_z about
/// the inliers' centre. Left as it is (returns false) with fewer than 200 inliers or a tilt over 5°.
bool level_on_support_plane(msg::RgbdFrame& frame, double plane_z);

class Segmenter {
 public:
  Segmenter(Palette palette, SegmentOptions options);
  /// The frame must pass vision::check_frame.
  [[nodiscard]] SegmentResult segment(const msg::RgbdFrame& frame) const;
  [[nodiscard]] const Palette& palette() const { return palette_; }

 private:
  Palette palette_;
  SegmentOptions options_;
};

}  // namespace sgflow::detector
