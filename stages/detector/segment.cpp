#include "segment.hpp"

#include "frame.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace sgflow::detector {

// ---- palette -----------------------------------------------------------------------------------------

namespace {

Palette parse_palette(const YAML::Node& root, const std::string& file_name, int& context_line);

}  // namespace

Palette Palette::parse(const std::string& yaml, const std::string& file_name) {
  YAML::Node root;
  int context_line = 1;
  try {
    root = YAML::Load(yaml);
    return parse_palette(root, file_name, context_line);
  } catch (const YAML::Exception& e) {
    // Syntax errors, and the net under the kind checks of parse_palette: always FILE:LINE:COL.
    if (e.mark.is_null()) throw std::runtime_error(file_name + ":" + std::to_string(context_line) + ":1: unexpected YAML structure (" + e.msg + ")");
    throw std::runtime_error(file_name + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

namespace {

Palette parse_palette(const YAML::Node& root, const std::string& file_name, int& context_line) {
  auto where = [&](const YAML::Node& n) {
    return file_name + ":" + std::to_string(n.Mark().line + 1) + ":" + std::to_string(n.Mark().column + 1) + ": ";
  };
  // Names and states are non-empty single values (`name: !tag` is an empty scalar); numbers are finite
  // (`.nan` and `.inf` read as doubles).
  auto text = [&](const YAML::Node& n, const std::string& what) {
    if (!n.IsScalar() || n.Scalar().empty()) throw std::runtime_error(where(n) + what + " must be a single, non-empty value");
    return n.Scalar();
  };
  auto number = [&](const YAML::Node& n, const std::string& what) {
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      throw std::runtime_error(where(n) + what + " must be a number");
    }
    if (!std::isfinite(v)) throw std::runtime_error(where(n) + what + " must be a finite number");
    return v;
  };
  if (!root.IsMap() || !root["classes"] || !root["classes"].IsSequence()) {
    throw std::runtime_error(file_name + ":1:1: a palette file is a mapping with a `classes:` list");
  }
  Palette p;
  p.file = file_name;
  auto vec3 = [&](const YAML::Node& n, const std::string& what) {
    if (!n.IsSequence() || n.size() != 3) throw std::runtime_error(where(n) + what + " must be a list of three numbers");
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
      try {
        v[k] = n[static_cast<std::size_t>(k)].as<double>();
      } catch (const YAML::Exception&) {
        throw std::runtime_error(where(n) + what + " must be a list of three numbers");
      }
      if (!std::isfinite(v[k])) throw std::runtime_error(where(n) + what + " must be a list of three finite numbers");
    }
    return v;
  };
  for (const auto& c : root["classes"]) {
    if (!c.IsMap() || !c["name"] || !c["colors"] || !c["size"]) throw std::runtime_error(where(c) + "a class needs name, colors and size");
    context_line = c.Mark().line + 1;
    PaletteClass k;
    k.name = text(c["name"], "a class's name");
    if (!c["colors"].IsSequence() || c["colors"].size() == 0) throw std::runtime_error(where(c["colors"]) + "class '" + k.name + "': colors must be a non-empty list");
    for (const auto& col : c["colors"]) {
      const Eigen::Vector3d v = vec3(col, "class '" + k.name + "': a colour");
      if (v.minCoeff() < 0 || v.maxCoeff() > 1) throw std::runtime_error(where(col) + "class '" + k.name + "': colour components lie in 0..1");
      k.colors.push_back(v.cast<float>());
    }
    if (const auto mix = c["mix"]) {
      if (!mix.IsSequence() || mix.size() != k.colors.size()) throw std::runtime_error(where(mix) + "class '" + k.name + "': mix needs one share per colour");
      double total = 0;
      for (const auto& m : mix) {
        k.mix.push_back(number(m, "class '" + k.name + "': a share of mix"));
        if (k.mix.back() < 0) throw std::runtime_error(where(m) + "class '" + k.name + "': a share of mix is negative");
        total += k.mix.back();
      }
      if (std::abs(total - 1.0) > 0.02) throw std::runtime_error(where(mix) + "class '" + k.name + "': the shares of mix add up to 1");
    }
    if (const auto top = c["top"]) {
      const std::string t = text(top, "class '" + k.name + "': top");
      if (t == "flat") k.top = PaletteClass::Top::kFlat;
      else if (t == "round") k.top = PaletteClass::Top::kRound;
      else if (t != "any") throw std::runtime_error(where(top) + "class '" + k.name + "': top is flat, round or any, not '" + t + "'");
    }
    k.size = vec3(c["size"], "class '" + k.name + "': size");
    if (k.size.minCoeff() <= 0) throw std::runtime_error(where(c["size"]) + "class '" + k.name + "': size must be positive");
    if (const auto parts = c["parts"]) {
      if (!parts.IsSequence()) throw std::runtime_error(where(parts) + "class '" + k.name + "': parts must be a list");
      for (const auto& q : parts) {
        if (!q.IsMap() || !q["name"] || !q["size"] || !q["state"]) {
          throw std::runtime_error(where(q) + "class '" + k.name + "': a part needs name, size and state");
        }
        PaletteClass::Part part;
        part.name = text(q["name"], "class '" + k.name + "': a part's name");
        part.size = vec3(q["size"], "class '" + k.name + "': part '" + part.name + "': size");
        part.state = text(q["state"], "class '" + k.name + "': part '" + part.name + "': state");
        if (part.size.minCoeff() <= 0) throw std::runtime_error(where(q["size"]) + "class '" + k.name + "': part '" + part.name + "': size must be positive");
        if (part.size.y() > part.size.x()) {
          throw std::runtime_error(where(q["size"]) + "class '" + k.name + "': part '" + part.name + "': size is [width, thickness, height], width first");
        }
        k.parts.push_back(std::move(part));
      }
    }
    for (const auto& other : p.classes) {
      if (other.name == k.name) throw std::runtime_error(where(c) + "class '" + k.name + "' is listed twice");
    }
    p.classes.push_back(std::move(k));
  }
  if (p.classes.empty()) throw std::runtime_error(file_name + ":1:1: the palette lists no classes");
  return p;
}

}  // namespace

Palette Palette::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the palette file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

// ---- segmentation ------------------------------------------------------------------------------------
//
// Issue 21: the same output as before (segment_reference.cpp, kept for the tests and the benchmark), at a
// fraction of the cost. The old code rebuilt every group's statistics (copies of its pixels, seven
// selections) on each of up to four merge passes and once more to classify, and again for the union of
// each candidate pair and each class. Here the per-pixel passes are linear and allocation-free, a
// group's colour statistics are computed once and again only after a merge changed that group, the
// union's shape once per pair of groups (kept until one of them changes), and the full statistics once,
// for the groups that are classified. Every figure is computed from the same values in the same order
// as before (floating-point sums are not reordered), so the detections are identical, not merely close.

namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  }
  // The root of a set is its lowest member.
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

// Scratch of select_ranks: each value's bucket, the values of the buckets of the two ranks, and those of
// a bucket refined again, one list per level.
constexpr int kRefinements = 2;
struct Selection {
  std::vector<std::uint8_t> bucket;
  std::vector<float> first, second;
  std::array<std::vector<float>, kRefinements> inner;
};

// Per-pixel scratch, kept per thread between frames: allocating and faulting in ~10 MB per 640x480
// frame cost more than the segmentation itself. Every pixel's fg is written by the foreground pass;
// the other entries are read only where fg is set (written this frame), so nothing is cleared.
struct Workspace {
  std::vector<Eigen::Vector3f> point;
  std::vector<Eigen::Vector2f> chroma;
  std::vector<float> depth;
  std::vector<char> fg;
  std::vector<std::uint8_t> peak;  // max(r, g, b)
  std::vector<int> label;          // region (foreground pixels only)
  UnionFind uf{0};                 // over pixels
  std::vector<std::pair<std::uint64_t, int>> edges;  // border pixel pairs (lower region << 32 | higher region) and a run of them
  std::vector<int> region_pixels;          // every region's pixels (ascending), region after region
  std::vector<int> fg_pixels;              // the foreground pixels, ascending
  std::vector<int> gathered;               // one group's or one pair's pixels
  std::array<std::vector<float>, 3> axis;  // selection scratch
  std::vector<float> depths;
  Selection selection;
  std::vector<int> group_pixels;  // the classified groups' pixels, group after group
  std::vector<float> ray_steep, ray_shallow;  // per column: the most and least height gained per metre of depth (widened)
  std::vector<int> candidates;                // one row's undecided pixels
  void resize(std::size_t n) {
    point.resize(n);
    chroma.resize(n);
    depth.resize(n);
    fg.resize(n);
    peak.resize(n);
    label.resize(n);
    uf.parent.resize(n);
    fg_pixels.resize(n);
  }
};

Eigen::Vector2f chroma_of(const Eigen::Vector3f& c) {
  const float s = c.sum();
  if (s < 0.03F) return {1.0F / 3, 1.0F / 3};
  return {c.x() / s, c.y() / s};
}

// Saturation-like measure: distance of the chromaticity from grey.
float colourfulness(const Eigen::Vector2f& ch) { return (ch - Eigen::Vector2f(1.0F / 3, 1.0F / 3)).norm(); }

// A pixel's brightness, max(r, g, b) / 255, by its peak channel value.
struct BrightnessTable {
  std::array<float, 256> of{};
  BrightnessTable() {
    for (int v = 0; v < 256; ++v) of[static_cast<std::size_t>(v)] = static_cast<float>(static_cast<std::uint8_t>(v)) / 255.0F;
  }
};
const BrightnessTable kBright;

struct Colour {
  Eigen::Vector2f chroma = Eigen::Vector2f::Zero();
  float bright = 0;  // 90th percentile brightness
};

struct Shape {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero(), mean = Eigen::Vector3d::Zero();
  double e1 = 0, e2 = 0, height = 0;  // principal horizontal extents and height
  double depth = 0;
  double top_share = 0;  // share of points within 4 mm of the highest one
};

struct Region {
  std::size_t first = 0, count = 0;  // its pixels: Pass::ws_.group_pixels[first, first + count)
  Colour colour;
  Shape shape;
  bool covered = false;  // another region rests on it: its top is hidden, its shape cue unreliable
};

// Buckets of v[0, n) over [lo, lo + 255 / scale]: bucket[q] = min((v[q] - lo) * scale, 255), truncated,
// a monotone map (a lower bucket holds only smaller values); and how many values each bucket holds.
void bucket_values(const float* v, std::size_t n, float lo, float scale, std::uint8_t* bucket, std::array<std::uint32_t, 256>& histogram) {
  std::size_t q = 0;
#if defined(__SSE2__)
  // Sixteen at a time: min before the conversion is the same as after it (the values are not negative).
  const __m128 lo4 = _mm_set1_ps(lo), scale4 = _mm_set1_ps(scale), top = _mm_set1_ps(255.0F);
  auto four = [&](std::size_t at) { return _mm_cvttps_epi32(_mm_min_ps(_mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(v + at), lo4), scale4), top)); };
  for (; q + 16 <= n; q += 16) {
    const __m128i low = _mm_packs_epi32(four(q), four(q + 4)), high = _mm_packs_epi32(four(q + 8), four(q + 12));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bucket + q), _mm_packus_epi16(low, high));
  }
#endif
  for (; q < n; ++q) bucket[q] = static_cast<std::uint8_t>(std::min(static_cast<int>((v[q] - lo) * scale), 255));
  // Four histograms, in turn, so that runs of one bucket do not wait on their own increments.
  std::array<std::array<std::uint32_t, 256>, 4> part{};
  q = 0;
  for (; q + 4 <= n; q += 4) {
    ++part[0][bucket[q]];
    ++part[1][bucket[q + 1]];
    ++part[2][bucket[q + 2]];
    ++part[3][bucket[q + 3]];
  }
  for (; q < n; ++q) ++part[0][bucket[q]];
  for (std::size_t b = 0; b < 256; ++b) histogram[b] = part[0][b] + part[1][b] + part[2][b] + part[3][b];
}

// The bucket of the value of rank k, and how many values lie in lower buckets.
std::uint8_t locate(const std::array<std::uint32_t, 256>& histogram, std::size_t k, std::size_t& before) {
  before = 0;
  std::size_t b = 0;
  while (before + histogram[b] <= k) before += histogram[b++];
  return static_cast<std::uint8_t>(b);
}

// The values of v[0, n) in bucket b1 into out1 and, when b2 differs, those in b2 into out2 (their counts
// are known: the lists are sized already). The order within a bucket does not matter.
void gather_buckets(const float* v, const std::uint8_t* bucket, std::size_t n, std::uint8_t b1, std::uint8_t b2, float* out1, float* out2) {
  std::size_t q = 0;
#if defined(__SSE2__)
  const __m128i m1 = _mm_set1_epi8(static_cast<char>(b1)), m2 = _mm_set1_epi8(static_cast<char>(b2));
  for (; q + 16 <= n; q += 16) {
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(bucket + q));
    auto first = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(b, m1)));
    auto second = b2 == b1 ? 0U : static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(b, m2)));
    for (; first != 0; first &= first - 1) *out1++ = v[q + static_cast<std::size_t>(__builtin_ctz(first))];
    for (; second != 0; second &= second - 1) *out2++ = v[q + static_cast<std::size_t>(__builtin_ctz(second))];
  }
#endif
  for (; q < n; ++q) {
    if (bucket[q] == b1) *out1++ = v[q];
    else if (bucket[q] == b2) *out2++ = v[q];
  }
}

// The value of rank k of a[0, m) (reordered): a bucket too large for a plain selection is refined by
// a histogram over its own least and greatest values, up to kRefinements times.
float select_within(float* a, std::size_t m, std::size_t k, Selection& s, int level) {
  constexpr std::size_t kPlain = 64;  // values: std::nth_element
  if (m > kPlain && level < kRefinements) {
    float lo = a[0], hi = a[0];
    for (std::size_t q = 1; q < m; ++q) {
      lo = std::min(lo, a[q]);
      hi = std::max(hi, a[q]);
    }
    if (!(hi > lo)) return a[k];  // all equal
    const float scale = 255.0F / (hi - lo);
    if (std::isfinite(scale) && scale > 0) {
      s.bucket.resize(m);
      std::array<std::uint32_t, 256> histogram{};
      bucket_values(a, m, lo, scale, s.bucket.data(), histogram);
      std::size_t before = 0;
      const std::uint8_t b = locate(histogram, k, before);
      std::vector<float>& inner = s.inner[static_cast<std::size_t>(level)];
      inner.resize(histogram[b]);
      gather_buckets(a, s.bucket.data(), m, b, b, inner.data(), nullptr);
      return select_within(inner.data(), inner.size(), k - before, s, level + 1);
    }
  }
  std::nth_element(a, a + static_cast<long>(k), a + static_cast<long>(m));
  return a[k];
}

// The values of ranks k1 <= k2 (0-based) of v[0, n), whose least and greatest values are lo and hi:
// exactly what std::nth_element finds (the value of a rank does not depend on how it is found). A
// histogram of 256 buckets over [lo, hi] (a monotone map: a lower bucket holds only smaller values),
// then a selection within the bucket of each rank.
std::pair<float, float> select_ranks(const float* v, std::size_t n, float lo, float hi, std::size_t k1, std::size_t k2, Selection& s) {
  const float scale = 255.0F / (hi - lo);
  if (!(hi > lo) || !std::isfinite(scale) || !(scale > 0)) {  // all equal, or a range a float cannot scale: plain selection
    s.first.assign(v, v + n);
    std::nth_element(s.first.begin(), s.first.begin() + static_cast<long>(k1), s.first.end());
    const float a = s.first[k1];
    std::nth_element(s.first.begin(), s.first.begin() + static_cast<long>(k2), s.first.end());
    return {a, s.first[k2]};
  }
  s.bucket.resize(n);
  std::array<std::uint32_t, 256> histogram{};
  bucket_values(v, n, lo, scale, s.bucket.data(), histogram);
  std::size_t before1 = 0, before2 = 0;
  const std::uint8_t b1 = locate(histogram, k1, before1), b2 = locate(histogram, k2, before2);
  s.first.resize(histogram[b1]);
  s.second.resize(b2 == b1 ? 0 : histogram[b2]);
  gather_buckets(v, s.bucket.data(), n, b1, b2, s.first.data(), s.second.data());
  const float a = select_within(s.first.data(), s.first.size(), k1 - before1, s, 0);
  if (b2 == b1) return {a, select_within(s.first.data(), s.first.size(), k2 - before1, s, 0)};
  return {a, select_within(s.second.data(), s.second.size(), k2 - before2, s, 0)};
}

// A multi-coloured class's colours as chromaticities, and whether they tell each other apart.
struct ClassColours {
  std::vector<Eigen::Vector2f> chroma;
  bool distinct = true;
};

}  // namespace

Segmenter::Segmenter(Palette palette, SegmentOptions options) : palette_(std::move(palette)), options_(std::move(options)) {
  const auto& w = options_.workspace;
  if (!w.empty() && (w.size() != 4 || !(w[0] < w[1]) || !(w[2] < w[3]))) {
    throw std::invalid_argument("workspace: give four numbers [x_min, x_max, y_min, y_max] with x_min < x_max and y_min < y_max (or leave it empty)");
  }
}

namespace {

// One frame's segmentation, step by step: foreground pixels, colour- and depth-continuous regions, their
// borders, small regions absorbed, multi-coloured classes merged, then each region classified. The
// steps share the per-pixel scratch (kept per thread) and the frame.
class Pass {
 public:
  Pass(const msg::RgbdFrame& frame, const Palette& palette, const SegmentOptions& options, Workspace& ws)
      : f(frame), palette_(palette), options_(options), cam(vision::CameraModel::of(frame)), w(cam.width), h(cam.height),
        n(static_cast<std::size_t>(w) * static_cast<std::size_t>(h)), ws_(ws) {
    ws_.resize(n);
  }

  SegmentResult run() {
    foreground();
    initial_regions();
    borders();
    absorb_small_regions();
    merge_multicoloured();
    classify();
    std::sort(result.segments.begin(), result.segments.end(), [](const Segment& a, const Segment& b) {
      return std::tie(a.detection.box.x, a.detection.box.y) < std::tie(b.detection.box.x, b.detection.box.y);
    });
    return std::move(result);
  }

 private:
  static std::size_t at(int i) { return static_cast<std::size_t>(i); }

  // 1. Foreground: pixels with valid depth between the plane's cut and the largest height. A pixel's
  //    height is first bounded cheaply, four pixels at a time in float: z = tz + d * (slope of its
  //    column + slope of its row) along its ray, with the slopes widened by 1e-6 of their magnitudes
  //    (float rounding of the slopes, their sum and the product is below 2.5e-7 of them; the exact
  //    computation's below 1e-15) and the cuts by 1e-9 of their and tz's magnitude, then rounded
  //    outwards to float. Only the pixels the bounds cannot decide are back-projected, exactly as before.
  void foreground() {
    const double cut_lo = options_.plane_z + options_.min_height, cut_hi = options_.plane_z + options_.max_height;
    const Eigen::Matrix3d rot = cam.camera_in_base.linear();
    const double tz = cam.camera_in_base.translation().z();
    constexpr double kWiden = 1e-6, kCutWiden = 1e-9;
    // The cuts relative to the camera's height, widened, then rounded outwards to float.
    const double below = cut_lo - tz - kCutWiden * (std::abs(tz) + std::abs(cut_lo)) - 1e-12;
    const double above = cut_hi - tz + kCutWiden * (std::abs(tz) + std::abs(cut_hi)) + 1e-12;
    float below_f = static_cast<float>(below), above_f = static_cast<float>(above);
    if (static_cast<double>(below_f) > below) below_f = std::nextafter(below_f, -std::numeric_limits<float>::infinity());
    if (static_cast<double>(above_f) < above) above_f = std::nextafter(above_f, std::numeric_limits<float>::infinity());
    std::vector<float>& steepest = ws_.ray_steep;
    std::vector<float>& shallowest = ws_.ray_shallow;
    steepest.resize(static_cast<std::size_t>(w));
    shallowest.resize(static_cast<std::size_t>(w));
    ws_.candidates.resize(static_cast<std::size_t>(w));
    for (int u = 0; u < w; ++u) {
      const double k = rot(2, 0) * ((u - cam.cx) / cam.fx);
      steepest[at(u)] = static_cast<float>(k + kWiden * std::abs(k));
      shallowest[at(u)] = static_cast<float>(k - kWiden * std::abs(k));
    }
    // Locals (not members) so that the byte stores into fg do not make the compiler reload them.
    const int width = w, height = h;
    const float* steep_x = steepest.data();
    const float* shallow_x = shallowest.data();
    const float* depth_in = f.depth.data();
    const std::uint8_t* rgb = f.rgb.data();
    char* fg = ws_.fg.data();
    float* depth = ws_.depth.data();
    Eigen::Vector3f* point = ws_.point.data();
    std::uint8_t* peak = ws_.peak.data();
    Eigen::Vector2f* chroma = ws_.chroma.data();
    int* listed = ws_.fg_pixels.data();
    int* parent = ws_.uf.parent.data();
    int* candidates = ws_.candidates.data();
    const double jump = options_.depth_jump, jump_rel = options_.depth_jump_rel, chroma_threshold = options_.chroma_threshold;
    // The depth-continuity and chromaticity tests, on locals.
    auto joined = [&](std::size_t a, std::size_t b) {
      const float da = depth[a], db = depth[b];
      return std::abs(da - db) < jump + jump_rel * std::min(da, db) && (chroma[a] - chroma[b]).lpNorm<1>() < chroma_threshold;
    };
    auto find = [parent](int x) {
      while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
      }
      return x;
    };
    int invalid = 0, foreground = 0;
    for (int v = 0; v < height; ++v) {
      const double ky = rot(2, 1) * ((v - cam.cy) / cam.fy), kz = rot(2, 2);
      const float steep = static_cast<float>(ky + kz + kWiden * (std::abs(ky) + std::abs(kz)));
      const float shallow = static_cast<float>(ky + kz - kWiden * (std::abs(ky) + std::abs(kz)));
      const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
      const float* d_row = depth_in + row;
      std::memset(fg + row, 0, static_cast<std::size_t>(width));
      // The row's undecided pixels (valid, not zero, not surely under or over the band), ascending.
      int undecided = 0, u = 0;
#if defined(__SSE2__)
      const __m128 zero = _mm_setzero_ps(), inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
      const __m128 below4 = _mm_set1_ps(below_f), above4 = _mm_set1_ps(above_f), steep4 = _mm_set1_ps(steep), shallow4 = _mm_set1_ps(shallow);
      for (; u + 4 <= width; u += 4) {
        const __m128 d = _mm_loadu_ps(d_row + u);
        // NaN fails every ordered comparison: valid is d >= 0 and not infinite.
        const __m128 valid = _mm_and_ps(_mm_cmpge_ps(d, zero), _mm_cmplt_ps(d, inf));
        invalid += 4 - __builtin_popcount(static_cast<unsigned>(_mm_movemask_ps(valid)));
        const __m128 under = _mm_cmple_ps(_mm_mul_ps(d, _mm_add_ps(_mm_loadu_ps(steep_x + u), steep4)), below4);
        const __m128 over = _mm_cmpgt_ps(_mm_mul_ps(d, _mm_add_ps(_mm_loadu_ps(shallow_x + u), shallow4)), above4);
        const __m128 open = _mm_andnot_ps(_mm_or_ps(under, over), _mm_and_ps(valid, _mm_cmpneq_ps(d, zero)));
        for (auto bits = static_cast<unsigned>(_mm_movemask_ps(open)); bits != 0; bits &= bits - 1) candidates[undecided++] = u + __builtin_ctz(bits);
      }
#endif
      for (; u < width; ++u) {
        const float d = d_row[u];
        if (!(d >= 0.0F) || d == std::numeric_limits<float>::infinity()) {  // NaN, infinite or negative
          ++invalid;
          continue;
        }
        if (d == 0 || d * (steep_x[u] + steep) <= below_f || d * (shallow_x[u] + shallow) > above_f) continue;  // surely under or over the band
        candidates[undecided++] = u;
      }
      for (int c = 0; c < undecided; ++c) {
        const int x = candidates[c];
        const std::size_t i = row + static_cast<std::size_t>(x);
        const float d = d_row[x];
        const Eigen::Vector3d p = cam.backproject(x, v, d);
        if (p.z() <= cut_lo || p.z() > cut_hi) continue;
        fg[i] = 1;
        depth[i] = d;
        point[i] = p.cast<float>();
        const std::uint8_t r = rgb[3 * i], g = rgb[3 * i + 1], b = rgb[3 * i + 2];
        peak[i] = std::max({r, g, b});
        // kBright.of[c] is c / 255.0F: the same vector as Eigen::Vector3f(r, g, b) / 255.0F.
        chroma[i] = chroma_of(Eigen::Vector3f(kBright.of[r], kBright.of[g], kBright.of[b]));
        listed[foreground++] = static_cast<int>(i);
        // 2. (below) joined to its left and upper neighbours.
        const bool left = x > 0 && fg[i - 1] && joined(i - 1, i);
        const std::size_t up = i - static_cast<std::size_t>(width);
        const bool upper = v > 0 && fg[up] && joined(up, i);
        if (left && upper) {
          const int a = find(static_cast<int>(i - 1)), e = find(static_cast<int>(up));
          parent[i] = std::min(a, e);
          if (a != e) parent[std::max(a, e)] = std::min(a, e);
        } else if (left) {
          parent[i] = find(static_cast<int>(i - 1));
        } else if (upper) {
          parent[i] = find(static_cast<int>(up));
        } else {
          parent[i] = static_cast<int>(i);
        }
      }
    }
    result.invalid_depth += invalid;
    result.foreground_pixels += foreground;
    fg_count = static_cast<std::size_t>(foreground);
  }

  bool continuous(std::size_t a, std::size_t b) const {
    const float da = ws_.depth[a], db = ws_.depth[b];
    return std::abs(da - db) < options_.depth_jump + options_.depth_jump_rel * std::min(da, db);
  }

  // 2. Regions: union of 4-neighbours that are depth-continuous and of similar chromaticity, done by the
  //    foreground pass (each pixel looks left and up; both tests are symmetric). A set's root is its lowest
  //    pixel, the first of it in scan order: regions are numbered in that order.
  void initial_regions() {
    const Eigen::Vector2f* chroma = ws_.chroma.data();
    int* parent = ws_.uf.parent.data();
    auto find = [parent](int x) {
      while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
      }
      return x;
    };
    // Labels, sizes and chromaticity sums (in pixel order, as before) over the foreground, ascending.
    int* label = ws_.label.data();
    const int* listed = ws_.fg_pixels.data();
    // The sums of the region of the last pixel stay in registers until the region changes: the same
    // additions in the same order, without a round trip through memory per pixel.
    int current = -1, size = 0;
    Eigen::Vector2f sum = Eigen::Vector2f::Zero();
    for (std::size_t q = 0; q < fg_count; ++q) {
      const int i = listed[q];
      const int r = find(i);
      int l = 0;
      if (r == i) {
        l = static_cast<int>(region_size.size());
        region_size.push_back(0);
        region_chroma.emplace_back(Eigen::Vector2f::Zero());
      } else {
        l = label[r];
      }
      label[i] = l;
      if (l != current) {
        if (current >= 0) {
          region_size[at(current)] = size;
          region_chroma[at(current)] = sum;
        }
        current = l;
        size = region_size[at(l)];
        sum = region_chroma[at(l)];
      }
      ++size;
      sum += chroma[i];
    }
    if (current >= 0) {
      region_size[at(current)] = size;
      region_chroma[at(current)] = sum;
    }
    regions = static_cast<int>(region_size.size());
  }

  // Boundary lengths between depth-continuous neighbouring regions (ascending by region pair), each
  // region's whole boundary, and its neighbours (ascending).
  void borders() {
    const std::vector<int>& label = ws_.label;
    std::vector<std::pair<std::uint64_t, int>>& edges = ws_.edges;
    edges.clear();
    // Runs of one pair (a boundary crossed row after row) are counted before they are listed.
    std::uint64_t last = 0;
    int run = 0;
    auto add = [&](int a, int b) {
      const std::uint64_t k = static_cast<std::uint64_t>(std::min(a, b)) << 32 | static_cast<std::uint64_t>(std::max(a, b));
      if (run > 0 && k == last) {
        ++run;
        return;
      }
      if (run > 0) edges.emplace_back(last, run);
      last = k;
      run = 1;
    };
    // One pass: the depth-continuous pairs to the right and below, and whether the pixel is on its
    // region's boundary (to any other pixel), for telling islands from slivers.
    boundary.assign(at(regions), 0);
    const int* lab = label.data();
    const char* fg = ws_.fg.data();
    const std::size_t row = static_cast<std::size_t>(w);
    // Over the foreground list (ascending): the row advances as the index passes its end.
    int v = 0;
    std::size_t row_end = row;
    for (std::size_t q = 0; q < fg_count; ++q) {
      const std::size_t i = static_cast<std::size_t>(ws_.fg_pixels[q]);
      while (i >= row_end) {
        ++v;
        row_end += row;
      }
      const int u = static_cast<int>(i - (row_end - row));
      const int li = lab[i];
      // Off the foreground a label is stale (not cleared between frames): -1 there.
      const int right = u + 1 < w && fg[i + 1] ? lab[i + 1] : -1, below = v + 1 < h && fg[i + row] ? lab[i + row] : -1;
      if (right >= 0 && right != li && continuous(i, i + 1)) add(li, right);
      if (below >= 0 && below != li && continuous(i, i + row)) add(li, below);
      const bool edge = u == 0 || v == 0 || u + 1 == w || v + 1 == h || !fg[i - 1] || lab[i - 1] != li || right != li || !fg[i - row] ||
                        lab[i - row] != li || below != li;
      boundary[at(li)] += edge ? 1 : 0;
    }
    if (run > 0) edges.emplace_back(last, run);
    std::sort(edges.begin(), edges.end());
    for (std::size_t e = 0; e < edges.size();) {
      int count = 0;
      std::size_t end = e;
      for (; end < edges.size() && edges[end].first == edges[e].first; ++end) count += edges[end].second;
      border.push_back({static_cast<int>(edges[e].first >> 32), static_cast<int>(edges[e].first & 0xffffffffU), count});
      e = end;
    }
    // Neighbour lists in the order the pairs are listed: each one ascending by neighbour.
    neighbour_start.assign(at(regions) + 1, 0);
    for (const Border& b : border) {
      ++neighbour_start[at(b.a) + 1];
      ++neighbour_start[at(b.b) + 1];
    }
    for (std::size_t r = 0; r < at(regions); ++r) neighbour_start[r + 1] += neighbour_start[r];
    neighbours.resize(2 * border.size());
    std::vector<std::size_t> fill(neighbour_start.begin(), neighbour_start.end() - 1);
    for (const Border& b : border) {
      neighbours[fill[at(b.a)]++] = {b.b, b.count};
      neighbours[fill[at(b.b)]++] = {b.a, b.count};
    }
  }

  // 3. Small regions join their best-connected neighbour of the closest colour (smallest first): a fruit's
  //    speckles join its skin, a sliver of one block's face joins that block rather than the next.
  void absorb_small_regions() {
    for (int r = 0; r < regions; ++r) region_chroma[at(r)] /= static_cast<float>(region_size[at(r)]);
    merged = UnionFind(at(regions));
    std::vector<int> order(at(regions));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return region_size[at(a)] < region_size[at(b)]; });
    std::vector<int> grown(region_size);
    std::vector<std::pair<int, double>> by_root;  // neighbouring group and its weight, in order of first appearance
    for (const int r : order) {
      const int root = merged.find(r);
      if (grown[at(root)] >= options_.min_region) continue;
      by_root.clear();
      for (std::size_t q = neighbour_start[at(r)]; q < neighbour_start[at(r) + 1]; ++q) {
        const auto [nb, count] = neighbours[q];
        const int nr = merged.find(nb);
        const float dc = (region_chroma[at(r)] - region_chroma[at(nb)]).lpNorm<1>();
        // A region of another colour is joined only when it nearly encloses this one (a speckle on a skin),
        // not when they merely touch (the edge-on side of one block against the next).
        if (dc > 0.15F && count < boundary[at(r)] / 2) continue;
        if (nr == root) continue;
        auto it = std::find_if(by_root.begin(), by_root.end(), [&](const auto& e) { return e.first == nr; });
        if (it == by_root.end()) by_root.emplace_back(nr, 0.0), it = by_root.end() - 1;
        it->second += count / (1.0 + dc / 0.05);
      }
      if (by_root.empty()) continue;
      // The heaviest; of equal weights, the lowest root (as a max over a map ordered by root).
      std::pair<int, double> best = by_root.front();
      for (const auto& e : by_root) {
        if (e.second > best.second || (e.second == best.second && e.first < best.first)) best = e;
      }
      const int total = grown[at(root)] + grown[at(best.first)];
      merged.unite(root, best.first);
      grown[at(merged.find(root))] = total;
    }
  }

  // The pixels of every region, region after region, each region's ascending.
  void list_region_pixels() {
    const std::vector<int>& label = ws_.label;
    region_start.assign(at(regions) + 1, 0);
    for (int r = 0; r < regions; ++r) region_start[at(r) + 1] = region_start[at(r)] + at(region_size[at(r)]);
    ws_.region_pixels.resize(region_start.back());
    std::vector<std::size_t> fill(region_start.begin(), region_start.end() - 1);
    for (std::size_t q = 0; q < fg_count; ++q) {
      const int i = ws_.fg_pixels[q];
      ws_.region_pixels[fill[at(label[at(i)])]++] = i;
    }
  }

  // The groups of regions by their merged root: roots ascending, each group's regions ascending (the
  // order in which the old code concatenated a group's pixels).
  void regroup() {
    member_start.assign(at(regions) + 1, 0);
    std::vector<int> root(at(regions));
    for (int r = 0; r < regions; ++r) {
      root[at(r)] = merged.find(r);
      ++member_start[at(root[at(r)]) + 1];
    }
    for (std::size_t r = 0; r < at(regions); ++r) member_start[r + 1] += member_start[r];
    members.resize(at(regions));
    std::vector<std::size_t> fill(member_start.begin(), member_start.end() - 1);
    for (int r = 0; r < regions; ++r) members[fill[at(root[at(r)])]++] = r;
  }

  // Appends a group's pixels in that order.
  void gather(int root, std::vector<int>& out) const {
    for (std::size_t m = member_start[at(root)]; m < member_start[at(root) + 1]; ++m) {
      const int r = members[m];
      out.insert(out.end(), ws_.region_pixels.begin() + static_cast<long>(region_start[at(r)]),
                 ws_.region_pixels.begin() + static_cast<long>(region_start[at(r) + 1]));
    }
  }

  // Chromaticity (of the lit pixels when there are enough) and 90th percentile brightness, by a
  // histogram of the peak channel values (brightness takes 256 values).
  Colour colour(const int* pixels, std::size_t count) const {
    const std::vector<Eigen::Vector2f>& chroma = ws_.chroma;
    std::array<int, 256> histogram{};
    Eigen::Vector2f csum = Eigen::Vector2f::Zero(), call = Eigen::Vector2f::Zero();
    int ccount = 0;
    for (std::size_t q = 0; q < count; ++q) {
      const std::size_t i = at(pixels[q]);
      const std::uint8_t peak = ws_.peak[i];
      ++histogram[peak];
      call += chroma[i];
      if (kBright.of[peak] > 0.12F) {
        csum += chroma[i];
        ++ccount;
      }
    }
    Colour c;
    c.chroma = ccount > static_cast<int>(count) / 5 ? Eigen::Vector2f(csum / static_cast<float>(ccount)) : Eigen::Vector2f(call / static_cast<float>(count));
    const std::size_t rank = static_cast<std::size_t>(0.9 * static_cast<double>(count - 1));
    std::size_t below = 0;
    for (std::size_t v = 0; v < 256; ++v) {
      below += static_cast<std::size_t>(histogram[v]);
      if (below > rank) {
        c.bright = kBright.of[v];
        break;
      }
    }
    return c;
  }

  // The 3D statistics of pixels. `full`: also the horizontal bounds, the median depth and the top's
  // share (what classification needs beyond what `fits` does).
  Shape shape(const int* pixels, std::size_t count, bool full) const {
    const std::vector<Eigen::Vector3f>& point = ws_.point;
    Shape g;
    g.lo = Eigen::Vector3d::Constant(1e9);
    g.hi = Eigen::Vector3d::Constant(-1e9);
    g.mean = Eigen::Vector3d::Zero();
    std::array<std::vector<float>, 3>& axis = ws_.axis;
    std::vector<float>& depths = ws_.depths;
    for (int k = 0; k < 3; ++k) axis[at(k)].resize(count);
    depths.resize(full ? count : 0);
    float* xs = axis[0].data();
    float* ys = axis[1].data();
    float* zs = axis[2].data();
    float* dep = depths.data();
    const float* depth = ws_.depth.data();
    Eigen::Vector3f least = point[at(pixels[0])], most = least;
    float dlo = full ? depth[at(pixels[0])] : 0.0F, dhi = dlo;
    for (std::size_t q = 0; q < count; ++q) {
      const std::size_t i = at(pixels[q]);
      const Eigen::Vector3f& pf = point[i];
      xs[q] = pf.x();
      ys[q] = pf.y();
      zs[q] = pf.z();
      least = least.cwiseMin(pf);
      most = most.cwiseMax(pf);
      g.mean += pf.cast<double>();
      if (full) {
        dep[q] = depth[i];
        dlo = std::min(dlo, depth[i]);
        dhi = std::max(dhi, depth[i]);
      }
    }
    g.mean /= static_cast<double>(count);
    // Robust bounds: a few stray pixels of a neighbour (joined as a small region) must not stretch them.
    const auto lo_at = static_cast<std::size_t>(0.015 * static_cast<double>(count - 1)), hi_at = static_cast<std::size_t>(0.985 * static_cast<double>(count - 1));
    for (int k = full ? 0 : 2; k < 3; ++k) {
      const auto [lo, hi] = select_ranks(axis[at(k)].data(), count, least[k], most[k], lo_at, hi_at, ws_.selection);
      g.lo[k] = lo;
      g.hi[k] = hi;
    }
    if (full) g.depth = select_ranks(dep, count, dlo, dhi, count / 2, count / 2, ws_.selection).first;
    // Principal horizontal extents.
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    // These passes read the copies (xs[q], ys[q], zs[q] are point[pixels[q]]: the same values, in order).
    for (std::size_t q = 0; q < count; ++q) {
      const Eigen::Vector2d d = Eigen::Vector2f(xs[q], ys[q]).cast<double>() - g.mean.head<2>();
      cov += d * d.transpose();
    }
    const double a = cov(0, 0), b = cov(0, 1), c = cov(1, 1);
    const double angle = 0.5 * std::atan2(2 * b, a - c);
    const Eigen::Vector2d ax(std::cos(angle), std::sin(angle)), ay(-std::sin(angle), std::cos(angle));
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (std::size_t q = 0; q < count; ++q) {
      const Eigen::Vector2d p = Eigen::Vector2f(xs[q], ys[q]).cast<double>();
      x0 = std::min(x0, p.dot(ax));
      x1 = std::max(x1, p.dot(ax));
      y0 = std::min(y0, p.dot(ay));
      y1 = std::max(y1, p.dot(ay));
    }
    g.e1 = std::max(x1 - x0, y1 - y0);
    g.e2 = std::min(x1 - x0, y1 - y0);
    // A region that reaches down to the foreground cut stands on the plane.
    g.height = g.hi.z() - (g.lo.z() < options_.plane_z + options_.min_height + 0.004 ? options_.plane_z : g.lo.z());
    if (full) {
      int top = 0;
      for (std::size_t q = 0; q < count; ++q) top += zs[q] > g.hi.z() - 0.004 ? 1 : 0;
      g.top_share = static_cast<double>(top) / static_cast<double>(count);
    }
    return g;
  }

  double size_cost(const Region& r, const PaletteClass& k) const {
    const Shape& g = r.shape;
    Eigen::Vector2d s(k.size.x(), k.size.y());
    if (s.x() < s.y()) std::swap(s.x(), s.y());
    const double dh = (g.height - k.size.z()) / k.size.z();
    double c = dh > 0 ? std::pow(dh / 0.15, 2) : std::pow(dh / 0.25, 2);
    // Horizontal extents only bound the size from above (a view sees part of the footprint; a box
    // seen across its corner spans its diagonal).
    c += std::pow(std::max(0.0, g.e1 / s.norm() - 1.1) / 0.15, 2);
    c += std::pow(std::max(0.0, g.e2 / s.norm() - 1.1) / 0.15, 2);
    // A flat top puts a large share of the visible points within 4 mm of the highest; a round one
    // (the cap of a ball) about an eighth.
    if (!r.covered && k.top == PaletteClass::Top::kFlat && g.top_share < 0.3) c += std::pow((0.3 - g.top_share) / 0.07, 2);
    if (!r.covered && k.top == PaletteClass::Top::kRound && g.top_share > 0.25) c += std::pow((g.top_share - 0.25) / 0.07, 2);
    return c;
  }

  static double colour_cost(const Colour& g, const Eigen::Vector3f& albedo) {
    const Eigen::Vector2f ca = chroma_of(albedo);
    double c = (g.chroma - ca).norm() / 0.035;
    if (colourfulness(ca) < 0.06F) {
      const double expected = 0.93 * albedo.maxCoeff();
      c += std::abs(std::log((g.bright + 0.03) / (expected + 0.03))) / 0.35;
    }
    return c;
  }

  // The pixels class_colour_cost looks at: every stride-th of the region's, of those the lit ones.
  void colour_samples(const Region& g, std::vector<Eigen::Vector2f>& out) const {
    out.clear();
    const int* pixels = ws_.group_pixels.data() + g.first;
    const std::size_t stride = std::max<std::size_t>(1, g.count / 2000);
    for (std::size_t q = 0; q < g.count; q += stride) {
      const std::size_t i = at(pixels[q]);
      if (ws_.peak[i] >= 30) out.push_back(ws_.chroma[i]);
    }
  }

  // A class's colour cost over the region's pixels: each (lit) pixel takes its nearest class colour; the
  // mean chromaticity distance plus, when the class states its mix, how far the shares are from it.
  double class_colour_cost(const Region& g, const PaletteClass& k, const ClassColours& kc, const std::vector<Eigen::Vector2f>& samples) const {
    if (k.colors.size() == 1) return colour_cost(g.colour, k.colors[0]);
    if (samples.empty()) return colour_cost(g.colour, k.colors[0]);
    const std::vector<Eigen::Vector2f>& cc = kc.chroma;
    // Counts of the nearest colour, even and odd samples apart (two chains of increments, not one).
    counts.assign(2 * k.colors.size(), 0);
    squared.resize(cc.size());
    std::size_t parity = 0;
    double dist = 0;
    for (const Eigen::Vector2f& ch : samples) {
      float least = std::numeric_limits<float>::infinity();
      for (std::size_t c = 0; c < cc.size(); ++c) {
        squared[c] = (ch - cc[c]).squaredNorm();
        least = std::min(least, squared[c]);
      }
      // The nearest colour as comparing the distances themselves finds it: the first whose distance
      // (the root, norm()) equals the least; roots that round alike come from squares within 1e-6.
      const float bd = std::sqrt(least);
      std::size_t best = 0;
      for (std::size_t c = 0; c < cc.size(); ++c) {
        if (squared[c] == least || (squared[c] <= least * 1.000001F && std::sqrt(squared[c]) == bd)) {
          best = c;
          break;
        }
      }
      ++counts[2 * best + parity];
      parity ^= 1U;
      dist += bd;
    }
    share.resize(k.colors.size());
    for (std::size_t m = 0; m < share.size(); ++m) share[m] = static_cast<double>(counts[2 * m] + counts[2 * m + 1]);
    const int used = static_cast<int>(samples.size());
    double c = dist / used / 0.035;
    // Shares only tell classes apart when the colours do (a kiwi's two browns have one chromaticity).
    if (!k.mix.empty() && kc.distinct) {
      // A distant object shows few speckles: the shares say less the fewer pixels there are.
      const double trust = std::min(1.0, static_cast<double>(g.count) / 1500.0);
      for (std::size_t m = 0; m < share.size(); ++m) c += trust * std::abs(share[m] / used - k.mix[m]) / 0.08;
    }
    return c;
  }

  bool fits(const Shape& g, const PaletteClass& k) const {
    const double big = std::max(k.size.x(), k.size.y()), small = std::min(k.size.x(), k.size.y());
    return g.e1 <= big * options_.size_tolerance && g.e2 <= small * options_.size_tolerance + 0.01 &&
           g.height <= k.size.z() * options_.size_tolerance;
  }

  // A group's colour statistics, computed when first asked for after the group last changed.
  const Colour& group_colour(int root) {
    if (!colour_known[at(root)]) {
      std::vector<int>& px = ws_.gathered;
      px.clear();
      gather(root, px);
      group_colours[at(root)] = colour(px.data(), px.size());
      colour_known[at(root)] = 1;
    }
    return group_colours[at(root)];
  }

  // The shape of two groups' union (a's pixels, then b's), kept until one of them changes.
  const Shape& union_shape(int a, int b) {
    const auto k = std::make_pair(a, b);
    auto it = union_shapes.find(k);
    if (it == union_shapes.end()) {
      std::vector<int>& px = ws_.gathered;
      px.clear();
      gather(a, px);
      gather(b, px);
      it = union_shapes.emplace(k, shape(px.data(), px.size(), false)).first;
    }
    return it->second;
  }

  // 4. Multi-coloured classes: merge adjacent regions that are two colours of one class, one pair per
  //    pass, first in the order of the region pairs.
  void merge_multicoloured() {
    list_region_pixels();
    regroup();
    group_colours.assign(at(regions), Colour{});
    colour_known.assign(at(regions), 0);
    bool any = false;
    for (const PaletteClass& k : palette_.classes) any = any || k.colors.size() >= 2;
    if (!any) return;
    for (int pass = 0; pass < 4; ++pass) {
      bool changed = false;
      int kept = -1, gone = -1;
      for (const Border& e : border) {
        const int a = merged.find(e.a), b = merged.find(e.b);
        if (a == b || e.count < 3) continue;
        const Colour& ra = group_colour(a);
        const Colour& rb = group_colour(b);
        for (const PaletteClass& k : palette_.classes) {
          if (k.colors.size() < 2) continue;
          auto colour_of = [&](const Colour& g) {
            double best = 1e9;
            for (const auto& col : k.colors) best = std::min(best, colour_cost(g, col));
            return best;
          };
          if (colour_of(ra) > 2.0 || colour_of(rb) > 2.0) continue;
          if (!fits(union_shape(a, b), k)) continue;
          merged.unite(a, b);
          kept = std::min(a, b);
          gone = std::max(a, b);
          changed = true;
          break;
        }
        if (changed) break;
      }
      if (!changed) break;
      regroup();
      colour_known[at(kept)] = 0;
      for (auto it = union_shapes.begin(); it != union_shapes.end();) {
        const bool stale = it->first.first == kept || it->first.second == kept || it->first.first == gone || it->first.second == gone;
        it = stale ? union_shapes.erase(it) : std::next(it);
      }
    }
  }

  // 5. Classify: each group of enough pixels takes the palette class of least colour and size cost.
  void classify() {
    std::vector<Region> final_regions;
    ws_.group_pixels.clear();
    for (int root = 0; root < regions; ++root) {
      if (merged.find(root) != root) continue;
      std::size_t count = 0;
      for (std::size_t m = member_start[at(root)]; m < member_start[at(root) + 1]; ++m) count += at(region_size[at(members[m])]);
      if (static_cast<int>(count) < options_.min_pixels) continue;
      Region g;
      g.first = ws_.group_pixels.size();
      g.count = count;
      gather(root, ws_.group_pixels);
      final_regions.push_back(g);
    }
    for (Region& g : final_regions) {
      const int* pixels = ws_.group_pixels.data() + g.first;
      g.colour = colour(pixels, g.count);
      g.shape = shape(pixels, g.count, true);
    }
    for (Region& g : final_regions) {
      for (const Region& other : final_regions) {
        if (&other == &g) continue;
        const Shape& a = g.shape;
        const Shape& o = other.shape;
        const bool above = o.lo.z() > a.hi.z() - 0.015 && o.lo.z() < a.hi.z() + 0.015;
        const bool overlaps = o.lo.x() < a.hi.x() && o.hi.x() > a.lo.x() && o.lo.y() < a.hi.y() && o.hi.y() > a.lo.y();
        g.covered = g.covered || (above && overlaps);
      }
    }
    std::vector<ClassColours> class_colours(palette_.classes.size());
    for (std::size_t c = 0; c < palette_.classes.size(); ++c) {
      const PaletteClass& k = palette_.classes[c];
      if (k.colors.size() < 2) continue;
      ClassColours& kc = class_colours[c];
      for (const auto& col : k.colors) kc.chroma.push_back(chroma_of(col));
      for (std::size_t a = 0; a < kc.chroma.size(); ++a) {
        for (std::size_t b = a + 1; b < kc.chroma.size(); ++b) kc.distinct = kc.distinct && (kc.chroma[a] - kc.chroma[b]).norm() > 0.05F;
      }
    }
    std::vector<std::pair<std::uint16_t, int>> votes;
    std::vector<Eigen::Vector2f> samples;
    const std::vector<double>& room = options_.workspace;
    for (const Region& g : final_regions) {
      const Shape& shp = g.shape;
      if (room.size() == 4 && !(shp.mean.x() >= room[0] && shp.mean.x() <= room[1] && shp.mean.y() >= room[2] && shp.mean.y() <= room[3])) {
        ++result.outside_workspace;
        continue;
      }
      bool sampled = false;
      // The class of least cost, the first in palette order of equal ones. Single-coloured classes
      // first (cheap); then a multi-coloured class's colour cost (a pass over the samples) only when its
      // size cost alone, a lower bound of its total (colour costs are not negative), leaves it a chance:
      // neither above the best so far (nor equal to it from a later class) nor above max_cost (a region
      // whose best class costs more is dropped whichever class that is).
      double best = 1e18;
      const PaletteClass* cls = nullptr;
      std::size_t cls_index = 0;
      auto offer = [&](std::size_t c, double total) {
        if (total < best || (cls != nullptr && total == best && c < cls_index)) {
          best = total;
          cls = &palette_.classes[c];
          cls_index = c;
        }
      };
      for (std::size_t c = 0; c < palette_.classes.size(); ++c) {
        const PaletteClass& k = palette_.classes[c];
        if (k.colors.size() == 1) offer(c, class_colour_cost(g, k, class_colours[c], samples) + size_cost(g, k));
      }
      for (std::size_t c = 0; c < palette_.classes.size(); ++c) {
        const PaletteClass& k = palette_.classes[c];
        if (k.colors.size() == 1) continue;
        const double size = size_cost(g, k);
        if (size > options_.max_cost || size > best || (cls != nullptr && size == best && c > cls_index)) continue;
        if (!sampled) colour_samples(g, samples);
        sampled = true;
        offer(c, class_colour_cost(g, k, class_colours[c], samples) + size);
      }
      if (!cls || best > options_.max_cost || shp.e2 < 0.004) {  // nothing fits, or a sliver (an edge-on surface)
        ++result.unknown;
        continue;
      }
      Segment s;
      s.cost = best;
      s.pixels.assign(ws_.group_pixels.begin() + static_cast<long>(g.first), ws_.group_pixels.begin() + static_cast<long>(g.first + g.count));
      msg::Detection& d = s.detection;
      int u0 = w, v0 = h, u1 = -1, v1 = -1;
      // pi / w and pi % w without a division per pixel: the list ascends within each region, so the
      // row mostly advances; a step back (the next region of the group) starts it afresh.
      int row = s.pixels.front() / w, row_start = row * w;
      for (const int pi : s.pixels) {
        if (pi < row_start) {
          row = pi / w;
          row_start = row * w;
        }
        while (pi >= row_start + w) {
          ++row;
          row_start += w;
        }
        const int u = pi - row_start;
        u0 = std::min(u0, u);
        u1 = std::max(u1, u);
        v0 = std::min(v0, row);
        v1 = std::max(v1, row);
      }
      d.box = {static_cast<double>(u0), static_cast<double>(v0), static_cast<double>(u1 - u0 + 1), static_cast<double>(v1 - v0 + 1)};
      d.class_name = cls->name;
      d.score = std::exp(-best / 4.0);
      d.position_in_base = vision::to_msg(shp.mean);
      d.has_position = true;
      d.extent_min = vision::to_msg(shp.lo);
      d.extent_max = vision::to_msg(shp.hi);
      d.depth = shp.depth;
      d.pixels = static_cast<std::uint32_t>(s.pixels.size());
      if (!f.instance_mask.empty()) {
        // The instance most of it shows; of equal counts, the lowest id.
        votes.clear();
        for (const int pi : s.pixels) {
          const std::uint16_t id = f.instance_mask[at(pi)];
          auto it = std::find_if(votes.begin(), votes.end(), [&](const auto& e) { return e.first == id; });
          if (it == votes.end()) votes.emplace_back(id, 1);
          else ++it->second;
        }
        std::pair<std::uint16_t, int> top = votes.front();
        for (const auto& e : votes) {
          if (e.second > top.second || (e.second == top.second && e.first < top.first)) top = e;
        }
        if (top.first > 0 && top.first <= f.instance_names.size()) d.truth = f.instance_names[top.first - 1U];
      }
      result.segments.push_back(std::move(s));
    }
  }

  struct Border {
    int a, b, count;  // regions a < b, boundary pixel pairs
  };

  const msg::RgbdFrame& f;
  const Palette& palette_;
  const SegmentOptions& options_;
  const vision::CameraModel cam;
  const int w, h;
  const std::size_t n;
  Workspace& ws_;
  SegmentResult result;
  int regions = 0;
  std::vector<int> region_size;
  std::vector<Eigen::Vector2f> region_chroma;  // summed, then the mean
  std::size_t fg_count = 0;                     // foreground pixels: ws_.fg_pixels[0, fg_count), ascending
  std::vector<Border> border;
  std::vector<int> boundary;
  std::vector<std::size_t> neighbour_start;
  std::vector<std::pair<int, int>> neighbours;  // neighbour region, boundary pixel pairs
  UnionFind merged{0};                          // over regions
  std::vector<std::size_t> region_start;        // region r's pixels: ws_.region_pixels[region_start[r], region_start[r + 1])
  std::vector<std::size_t> member_start;        // group (by root) g's regions: members[member_start[g], member_start[g + 1])
  std::vector<int> members;
  std::vector<Colour> group_colours;
  std::vector<char> colour_known;
  std::map<std::pair<int, int>, Shape> union_shapes;
  mutable std::vector<double> share;
  mutable std::vector<float> squared;
  mutable std::vector<int> counts;
};

}  // namespace

SegmentResult Segmenter::segment(const msg::RgbdFrame& f) const {
  thread_local Workspace ws;
  return Pass(f, palette_, options_, ws).run();
}

namespace {

// The depth half of denoise_frame: out[x, y] = the element at valid / 2 in ascending order of the valid
// depths (finite, > 0) of the 5x5 window around (x, y), outside the image counting as invalid; 0 when
// fewer than 6 of the 25 are valid.
constexpr int kMinValidDepths = 6;

// Batcher's odd-even merge sort network for 32 inputs, less every comparator that touches an input of
// index 25 or more: with those inputs +inf they would not move anything, so what is left sorts 25.
std::vector<std::pair<int, int>> sort25_network() {
  std::vector<std::pair<int, int>> net;
  constexpr int n = 32;
  for (int p = 1; p < n; p <<= 1) {
    for (int k = p; k >= 1; k >>= 1) {
      for (int j = k % p; j + k < n; j += 2 * k) {
        for (int i = 0; i < k && i + j + k < n; ++i) {
          if ((i + j) / (2 * p) == (i + j + k) / (2 * p) && i + j + k < 25) net.emplace_back(i + j, i + j + k);
        }
      }
    }
  }
  return net;
}

const std::vector<std::pair<int, int>>& network() {
  static const std::vector<std::pair<int, int>> net = sort25_network();
  return net;
}

// One pixel at a time, the same network.
void depth_median_scalar(const std::vector<float>& padded, int pw, std::vector<float>& out, int w, int h) {
  const auto& net = network();
  constexpr float kNone = std::numeric_limits<float>::infinity();
  std::array<float, 25> v{};
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int k = 0, valid = 0;
      for (int dy = 0; dy < 5; ++dy) {
        for (int dx = 0; dx < 5; ++dx) {
          const float d = padded[static_cast<std::size_t>(y + dy) * static_cast<std::size_t>(pw) + static_cast<std::size_t>(x + dx)];
          valid += d < kNone ? 1 : 0;
          v[static_cast<std::size_t>(k++)] = d;
        }
      }
      for (const auto& [i, j] : net) {
        const float lo = std::min(v[static_cast<std::size_t>(i)], v[static_cast<std::size_t>(j)]);
        v[static_cast<std::size_t>(j)] = std::max(v[static_cast<std::size_t>(i)], v[static_cast<std::size_t>(j)]);
        v[static_cast<std::size_t>(i)] = lo;
      }
      out[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
          valid < kMinValidDepths ? 0.0F : v[static_cast<std::size_t>(valid / 2)];
    }
  }
}

#if defined(__SSE2__)
// Four pixels at a time: the window's 25 depths of each (invalid ones +inf) sorted by the network in
// SSE lanes, then each lane takes the element at its count of valid depths / 2.
void depth_median_sse(const std::vector<float>& padded, int pw, std::vector<float>& out, int w, int h) {
  const auto& net = network();
  constexpr float kNone = std::numeric_limits<float>::infinity();
  const __m128 inf4 = _mm_set1_ps(kNone);
  alignas(16) float sorted[25][4];
  alignas(16) std::int32_t counts[4];
  __m128 v[25];
  for (int y = 0; y < h; ++y) {
    for (int x0 = 0; x0 < w; x0 += 4) {
      __m128i valid = _mm_setzero_si128();
      int k = 0;
      for (int dy = 0; dy < 5; ++dy) {
        const float* row = &padded[static_cast<std::size_t>(y + dy) * static_cast<std::size_t>(pw) + static_cast<std::size_t>(x0)];
        for (int dx = 0; dx < 5; ++dx, ++k) {
          v[k] = _mm_loadu_ps(row + dx);
          valid = _mm_sub_epi32(valid, _mm_castps_si128(_mm_cmplt_ps(v[k], inf4)));  // a true lane is -1
        }
      }
      for (const auto& [i, j] : net) {
        const __m128 lo = _mm_min_ps(v[i], v[j]);
        v[j] = _mm_max_ps(v[i], v[j]);
        v[i] = lo;
      }
      for (int i = 0; i < 25; ++i) _mm_store_ps(sorted[i], v[i]);
      _mm_store_si128(reinterpret_cast<__m128i*>(counts), valid);
      for (int lane = 0; lane < 4 && x0 + lane < w; ++lane) {
        const int c = counts[lane];
        out[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x0 + lane)] =
            c < kMinValidDepths ? 0.0F : sorted[c / 2][lane];
      }
    }
  }
}
#endif

}  // namespace

namespace detail {

void median5x5_depth(const std::vector<float>& in, std::vector<float>& out, int w, int h, bool vectorised) {
  out.resize(in.size());
  if (w <= 0 || h <= 0) return;
  constexpr float kNone = std::numeric_limits<float>::infinity();
  const int pw = (w + 3) / 4 * 4 + 4;  // the image at (x + 2, y + 2), +inf around and room for a last four
  std::vector<float> padded(static_cast<std::size_t>(pw) * static_cast<std::size_t>(h + 4), kNone);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float v = in[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)];
      padded[static_cast<std::size_t>(y + 2) * static_cast<std::size_t>(pw) + static_cast<std::size_t>(x + 2)] =
          v > 0 && v < std::numeric_limits<float>::infinity() ? v : kNone;  // NaN too
    }
  }
#if defined(__SSE2__)
  if (vectorised) {
    depth_median_sse(padded, pw, out, w, h);
    return;
  }
#else
  (void)vectorised;
#endif
  depth_median_scalar(padded, pw, out, w, h);
}

}  // namespace detail

void denoise_frame(const msg::RgbdFrame& in, msg::RgbdFrame& out) {
  const int w = static_cast<int>(in.intrinsics.width), h = static_cast<int>(in.intrinsics.height);
  const std::size_t pixels = static_cast<std::size_t>(std::max(w, 0)) * static_cast<std::size_t>(std::max(h, 0));
  if (in.rgb.size() != 3 * pixels || in.depth.size() != pixels) {
    throw std::invalid_argument("denoise_frame: a " + std::to_string(w) + "x" + std::to_string(h) + " frame with " + std::to_string(in.rgb.size()) +
                                " colour bytes and " + std::to_string(in.depth.size()) + " depths");
  }
  out.rgb.resize(in.rgb.size());
  out.depth.resize(in.depth.size());
  if (pixels == 0) return;
  // Colour: OpenCV's 3x3 median, per channel, with the edge pixels repeated outside the image (what a
  // per-pixel median over the clamped window gives).
  const cv::Mat src(h, w, CV_8UC3, const_cast<std::uint8_t*>(in.rgb.data()));
  cv::Mat dst(h, w, CV_8UC3, out.rgb.data());
  cv::medianBlur(src, dst, 3);
  if (dst.data != out.rgb.data()) throw std::logic_error("denoise_frame: medianBlur wrote elsewhere");

  // Depth: a sorting network over each window, four pixels at a time where SSE2 is there (x86-64
  // always).
  detail::median5x5_depth(in.depth, out.depth, w, h, true);
}

bool level_on_support_plane(msg::RgbdFrame& frame, double plane_z) {
  const vision::CameraModel cam = vision::CameraModel::of(frame);
  constexpr int kStride = 4;
  std::vector<Eigen::Vector3d> points;
  for (int v = 0; v < cam.height; v += kStride) {
    for (int u = 0; u < cam.width; u += kStride) {
      const float d = frame.depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(cam.width) + static_cast<std::size_t>(u)];
      if (!(d > 0) || d == std::numeric_limits<float>::infinity()) continue;
      const Eigen::Vector3d p = cam.backproject(u, v, d);
      if (std::abs(p.z() - plane_z) < 0.03) points.push_back(p);
    }
  }
  // z = a x + b y + c, refitted on the points within a shrinking band of the last fit.
  Eigen::Vector3d abc(0.0, 0.0, plane_z);
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  std::size_t inliers = 0;
  for (const double band : {0.03, 0.012, 0.006}) {
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    inliers = 0;
    for (const auto& p : points) {
      if (std::abs(p.z() - (abc.x() * p.x() + abc.y() * p.y() + abc.z())) >= band) continue;
      const Eigen::Vector3d row(p.x(), p.y(), 1.0);
      ata += row * row.transpose();
      atb += row * p.z();
      sum += p.head<2>();
      ++inliers;
    }
    if (inliers < 200) return false;
    abc = ata.ldlt().solve(atb);
    centre = sum / static_cast<double>(inliers);
  }
  const Eigen::Vector3d normal = Eigen::Vector3d(-abc.x(), -abc.y(), 1.0).normalized();
  if (normal.z() < std::cos(5.0 * 3.14159265358979 / 180.0)) return false;
  const Eigen::Vector3d q(centre.x(), centre.y(), abc.x() * centre.x() + abc.y() * centre.y() + abc.z());
  Eigen::Isometry3d level = Eigen::Isometry3d::Identity();
  level.translate(Eigen::Vector3d(q.x(), q.y(), plane_z));
  level.rotate(Eigen::Quaterniond::FromTwoVectors(normal, Eigen::Vector3d::UnitZ()));
  level.translate(-q);
  frame.camera_in_base = vision::to_pose(level * cam.camera_in_base, frame.camera_in_base.parent, frame.camera_in_base.child);
  return true;
}

}  // namespace sgflow::detector
