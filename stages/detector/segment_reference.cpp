// The segmenter as it was before issue 21 (every region's statistics recomputed on each merge pass),
// kept verbatim for the tests and the benchmark only: they check that Segmenter gives the same output
// and measure the speed-up. Not part of the stage library.
#include "segment_reference.hpp"

#include "frame.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <unordered_map>

namespace sgflow::detector::reference {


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
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

struct Workspace {
  std::vector<Eigen::Vector3f> point;
  std::vector<Eigen::Vector2f> chroma;
  std::vector<char> fg;
  std::vector<float> depth;
  std::vector<int> label;
  UnionFind uf{0};
  void resize(std::size_t n) {
    point.resize(n);
    chroma.resize(n);
    fg.assign(n, 0);
    depth.assign(n, 0.0F);
    label.assign(n, -1);
    uf.parent.resize(n);
    std::iota(uf.parent.begin(), uf.parent.end(), 0);
  }
};

Eigen::Vector2f chroma_of(const Eigen::Vector3f& c) {
  const float s = c.sum();
  if (s < 0.03F) return {1.0F / 3, 1.0F / 3};
  return {c.x() / s, c.y() / s};
}

// Saturation-like measure: distance of the chromaticity from grey.
float colourfulness(const Eigen::Vector2f& ch) { return (ch - Eigen::Vector2f(1.0F / 3, 1.0F / 3)).norm(); }

struct Region {
  std::vector<int> pixels;
  Eigen::Vector2f chroma = Eigen::Vector2f::Zero();
  float bright = 0;  // 90th percentile brightness
  Eigen::Vector3d lo, hi, mean;
  double e1 = 0, e2 = 0, height = 0;  // principal horizontal extents and height
  double depth = 0;
  double top_share = 0;  // share of points within 4 mm of the highest one
  bool covered = false;  // another region rests on it: its top is hidden, its shape cue unreliable
};

}  // namespace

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
  // 1. Foreground: pixels with valid depth between the plane's cut and the largest height.
  void foreground() {
    std::vector<Eigen::Vector3f>& point = ws_.point;
    std::vector<Eigen::Vector2f>& chroma = ws_.chroma;
    std::vector<char>& fg = ws_.fg;
    std::vector<float>& depth = ws_.depth;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        const float d = f.depth[i];
        if (!std::isfinite(d) || d < 0) {
          ++result.invalid_depth;
          continue;
        }
        if (d == 0) continue;
        const Eigen::Vector3d p = cam.backproject(u, v, d);
        if (p.z() <= options_.plane_z + options_.min_height || p.z() > options_.plane_z + options_.max_height) continue;
        fg[i] = 1;
        depth[i] = d;
        point[i] = p.cast<float>();
        chroma[i] = chroma_of(Eigen::Vector3f(f.rgb[3 * i], f.rgb[3 * i + 1], f.rgb[3 * i + 2]) / 255.0F);
        ++result.foreground_pixels;
      }
    }
  }

  bool continuous(std::size_t a, std::size_t b) const {
    const float da = ws_.depth[a], db = ws_.depth[b];
    return std::abs(da - db) < options_.depth_jump + options_.depth_jump_rel * std::min(da, db);
  }
  bool similar(std::size_t a, std::size_t b) const { return (ws_.chroma[a] - ws_.chroma[b]).lpNorm<1>() < options_.chroma_threshold; }

  // 2. Regions: union of 4-neighbours that are depth-continuous and of similar chromaticity.
  void initial_regions() {
    const std::vector<char>& fg = ws_.fg;
    UnionFind& uf = ws_.uf;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        if (!fg[i]) continue;
        if (u + 1 < w && fg[i + 1] && continuous(i, i + 1) && similar(i, i + 1)) uf.unite(static_cast<int>(i), static_cast<int>(i + 1));
        const std::size_t down = i + static_cast<std::size_t>(w);
        if (v + 1 < h && fg[down] && continuous(i, down) && similar(i, down)) uf.unite(static_cast<int>(i), static_cast<int>(down));
      }
    }
    std::unordered_map<int, int> region_of_root;
    std::vector<int>& label = ws_.label;
    for (std::size_t i = 0; i < n; ++i) {
      if (!fg[i]) continue;
      const int r = uf.find(static_cast<int>(i));
      auto [it, added] = region_of_root.emplace(r, static_cast<int>(region_size.size()));
      if (added) region_size.push_back(0);
      label[i] = it->second;
      ++region_size[static_cast<std::size_t>(it->second)];
    }
    regions = static_cast<int>(region_size.size());
  }

  // Boundary lengths between depth-continuous neighbouring regions, each region's whole boundary, and
  // its neighbours.
  void borders() {
    const std::vector<int>& label = ws_.label;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        if (label[i] < 0) continue;
        for (const std::size_t j : {u + 1 < w ? i + 1 : i, v + 1 < h ? i + static_cast<std::size_t>(w) : i}) {
          if (j == i || label[j] < 0 || label[j] == label[i] || !continuous(i, j)) continue;
          ++border[{std::min(label[i], label[j]), std::max(label[i], label[j])}];
        }
      }
    }
    // Each region's whole boundary (to any other pixel), for telling islands from slivers.
    boundary.assign(static_cast<std::size_t>(regions), 0);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        if (label[i] < 0) continue;
        const bool edge = u == 0 || v == 0 || u + 1 == w || v + 1 == h || label[i - 1] != label[i] || label[i + 1] != label[i] ||
                          label[i - static_cast<std::size_t>(w)] != label[i] || label[i + static_cast<std::size_t>(w)] != label[i];
        boundary[static_cast<std::size_t>(label[i])] += edge ? 1 : 0;
      }
    }
    neighbours.assign(static_cast<std::size_t>(regions), {});
    for (const auto& [key, count] : border) {
      neighbours[static_cast<std::size_t>(key.first)].emplace_back(key.second, count);
      neighbours[static_cast<std::size_t>(key.second)].emplace_back(key.first, count);
    }
  }

  // 3. Small regions join their best-connected neighbour of the closest colour (smallest first): a fruit's
  //    speckles join its skin, a sliver of one block's face joins that block rather than the next.
  void absorb_small_regions() {
    const std::vector<int>& label = ws_.label;
    const std::vector<Eigen::Vector2f>& chroma = ws_.chroma;
    std::vector<Eigen::Vector2f> region_chroma(static_cast<std::size_t>(regions), Eigen::Vector2f::Zero());
    for (std::size_t i = 0; i < n; ++i) {
      if (label[i] >= 0) region_chroma[static_cast<std::size_t>(label[i])] += chroma[i];
    }
    for (int r = 0; r < regions; ++r) region_chroma[static_cast<std::size_t>(r)] /= static_cast<float>(region_size[static_cast<std::size_t>(r)]);
    merged = UnionFind(static_cast<std::size_t>(regions));
    std::vector<int> order(static_cast<std::size_t>(regions));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return region_size[static_cast<std::size_t>(a)] < region_size[static_cast<std::size_t>(b)]; });
    std::vector<int> grown(region_size);
    for (const int r : order) {
      const int root = merged.find(r);
      if (grown[static_cast<std::size_t>(root)] >= options_.min_region) continue;
      std::map<int, double> by_root;
      for (const auto& [nb, count] : neighbours[static_cast<std::size_t>(r)]) {
        const int nr = merged.find(nb);
        const float dc = (region_chroma[static_cast<std::size_t>(r)] - region_chroma[static_cast<std::size_t>(nb)]).lpNorm<1>();
        // A region of another colour is joined only when it nearly encloses this one (a speckle on a skin),
        // not when they merely touch (the edge-on side of one block against the next).
        if (dc > 0.15F && count < boundary[static_cast<std::size_t>(r)] / 2) continue;
        if (nr != root) by_root[nr] += count / (1.0 + dc / 0.05);
      }
      if (by_root.empty()) continue;
      const int best = std::max_element(by_root.begin(), by_root.end(), [](const auto& a, const auto& b) { return a.second < b.second; })->first;
      const int total = grown[static_cast<std::size_t>(root)] + grown[static_cast<std::size_t>(best)];
      merged.unite(root, best);
      grown[static_cast<std::size_t>(merged.find(root))] = total;
    }
  }

  // Region statistics over a grouping's pixels.
  Region build(const std::vector<int>& pixels) const {
    const std::vector<Eigen::Vector3f>& point = ws_.point;
    const std::vector<Eigen::Vector2f>& chroma = ws_.chroma;
    const std::vector<float>& depth = ws_.depth;
    Region g;
    g.pixels = pixels;
    std::vector<float> bright;
    bright.reserve(pixels.size());
    Eigen::Vector2f csum = Eigen::Vector2f::Zero(), call = Eigen::Vector2f::Zero();
    int ccount = 0;
    g.lo = Eigen::Vector3d::Constant(1e9);
    g.hi = Eigen::Vector3d::Constant(-1e9);
    g.mean = Eigen::Vector3d::Zero();
    std::vector<float> depths;
    depths.reserve(pixels.size());
    std::array<std::vector<double>, 3> axis;
    for (const int pi : pixels) {
      const std::size_t i = static_cast<std::size_t>(pi);
      const float b = static_cast<float>(std::max({f.rgb[3 * i], f.rgb[3 * i + 1], f.rgb[3 * i + 2]})) / 255.0F;
      bright.push_back(b);
      call += chroma[i];
      if (b > 0.12F) {
        csum += chroma[i];
        ++ccount;
      }
      const Eigen::Vector3d p = point[i].cast<double>();
      for (int k = 0; k < 3; ++k) axis[k].push_back(p[k]);
      g.mean += p;
      depths.push_back(depth[i]);
    }
    const float count = static_cast<float>(pixels.size());
    g.chroma = ccount > static_cast<int>(pixels.size()) / 5 ? Eigen::Vector2f(csum / static_cast<float>(ccount)) : Eigen::Vector2f(call / count);
    std::nth_element(bright.begin(), bright.begin() + static_cast<long>(0.9 * static_cast<double>(bright.size() - 1)), bright.end());
    g.bright = bright[static_cast<std::size_t>(0.9 * static_cast<double>(bright.size() - 1))];
    g.mean /= static_cast<double>(pixels.size());
    // Robust bounds: a few stray pixels of a neighbour (joined as a small region) must not stretch them.
    for (int k = 0; k < 3; ++k) {
      auto& v = axis[k];
      const auto lo_at = static_cast<long>(0.015 * static_cast<double>(v.size() - 1)), hi_at = static_cast<long>(0.985 * static_cast<double>(v.size() - 1));
      std::nth_element(v.begin(), v.begin() + lo_at, v.end());
      g.lo[k] = v[static_cast<std::size_t>(lo_at)];
      std::nth_element(v.begin(), v.begin() + hi_at, v.end());
      g.hi[k] = v[static_cast<std::size_t>(hi_at)];
    }
    std::nth_element(depths.begin(), depths.begin() + static_cast<long>(depths.size() / 2), depths.end());
    g.depth = depths[depths.size() / 2];
    // Principal horizontal extents.
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const int pi : pixels) {
      const Eigen::Vector2d d = point[static_cast<std::size_t>(pi)].head<2>().cast<double>() - g.mean.head<2>();
      cov += d * d.transpose();
    }
    const double a = cov(0, 0), b = cov(0, 1), c = cov(1, 1);
    const double angle = 0.5 * std::atan2(2 * b, a - c);
    const Eigen::Vector2d ax(std::cos(angle), std::sin(angle)), ay(-std::sin(angle), std::cos(angle));
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (const int pi : pixels) {
      const Eigen::Vector2d q = point[static_cast<std::size_t>(pi)].head<2>().cast<double>();
      x0 = std::min(x0, q.dot(ax));
      x1 = std::max(x1, q.dot(ax));
      y0 = std::min(y0, q.dot(ay));
      y1 = std::max(y1, q.dot(ay));
    }
    g.e1 = std::max(x1 - x0, y1 - y0);
    g.e2 = std::min(x1 - x0, y1 - y0);
    // A region that reaches down to the foreground cut stands on the plane.
    g.height = g.hi.z() - (g.lo.z() < options_.plane_z + options_.min_height + 0.004 ? options_.plane_z : g.lo.z());
    int top = 0;
    for (const int pi : pixels) top += point[static_cast<std::size_t>(pi)].z() > g.hi.z() - 0.004 ? 1 : 0;
    g.top_share = static_cast<double>(top) / static_cast<double>(pixels.size());
    return g;
  }

  double size_cost(const Region& g, const PaletteClass& k) const {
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
    if (!g.covered && k.top == PaletteClass::Top::kFlat && g.top_share < 0.3) c += std::pow((0.3 - g.top_share) / 0.07, 2);
    if (!g.covered && k.top == PaletteClass::Top::kRound && g.top_share > 0.25) c += std::pow((g.top_share - 0.25) / 0.07, 2);
    return c;
  }

  double colour_cost(const Region& g, const Eigen::Vector3f& albedo) const {
    const Eigen::Vector2f ca = chroma_of(albedo);
    double c = (g.chroma - ca).norm() / 0.035;
    if (colourfulness(ca) < 0.06F) {
      const double expected = 0.93 * albedo.maxCoeff();
      c += std::abs(std::log((g.bright + 0.03) / (expected + 0.03))) / 0.35;
    }
    return c;
  }

  // A class's colour cost over the region's pixels: each (lit) pixel takes its nearest class colour; the
  // mean chromaticity distance plus, when the class states its mix, how far the shares are from it.
  double class_colour_cost(const Region& g, const PaletteClass& k) const {
    const std::vector<Eigen::Vector2f>& chroma = ws_.chroma;
    if (k.colors.size() == 1) return colour_cost(g, k.colors[0]);
    std::vector<Eigen::Vector2f> cc;
    for (const auto& c : k.colors) cc.push_back(chroma_of(c));
    std::vector<double> share(k.colors.size(), 0.0);
    double dist = 0;
    int used = 0;
    const std::size_t stride = std::max<std::size_t>(1, g.pixels.size() / 2000);
    for (std::size_t q = 0; q < g.pixels.size(); q += stride) {
      const std::size_t i = static_cast<std::size_t>(g.pixels[q]);
      if (std::max({f.rgb[3 * i], f.rgb[3 * i + 1], f.rgb[3 * i + 2]}) < 30) continue;
      std::size_t best = 0;
      float bd = 1e9F;
      for (std::size_t c = 0; c < cc.size(); ++c) {
        const float d = (chroma[i] - cc[c]).norm();
        if (d < bd) {
          bd = d;
          best = c;
        }
      }
      share[best] += 1;
      dist += bd;
      ++used;
    }
    if (used == 0) return colour_cost(g, k.colors[0]);
    double c = dist / used / 0.035;
    // Shares only tell classes apart when the colours do (a kiwi's two browns have one chromaticity).
    bool distinct = true;
    for (std::size_t a = 0; a < cc.size(); ++a) {
      for (std::size_t b = a + 1; b < cc.size(); ++b) distinct = distinct && (cc[a] - cc[b]).norm() > 0.05F;
    }
    if (!k.mix.empty() && distinct) {
      // A distant object shows few speckles: the shares say less the fewer pixels there are.
      const double trust = std::min(1.0, static_cast<double>(g.pixels.size()) / 1500.0);
      for (std::size_t m = 0; m < share.size(); ++m) c += trust * std::abs(share[m] / used - k.mix[m]) / 0.08;
    }
    return c;
  }

  bool fits(const Region& g, const PaletteClass& k) const {
    const double big = std::max(k.size.x(), k.size.y()), small = std::min(k.size.x(), k.size.y());
    return g.e1 <= big * options_.size_tolerance && g.e2 <= small * options_.size_tolerance + 0.01 &&
           g.height <= k.size.z() * options_.size_tolerance;
  }

  // The current groups of regions (by their merged root) with their pixels.
  std::map<int, std::vector<int>> groups() {
    std::map<int, std::vector<int>> by_root;
    for (int r = 0; r < regions; ++r) {
      auto& dst = by_root[merged.find(r)];
      dst.insert(dst.end(), region_pixels[static_cast<std::size_t>(r)].begin(), region_pixels[static_cast<std::size_t>(r)].end());
    }
    return by_root;
  }

  // 4. Multi-coloured classes: merge adjacent regions that are two colours of one class.
  void merge_multicoloured() {
    const std::vector<int>& label = ws_.label;
    region_pixels.assign(static_cast<std::size_t>(regions), {});
    for (std::size_t i = 0; i < n; ++i) {
      if (label[i] >= 0) region_pixels[static_cast<std::size_t>(label[i])].push_back(static_cast<int>(i));
    }
    for (int pass = 0; pass < 4; ++pass) {
      auto by_root = groups();
      std::map<int, Region> stats;
      for (const auto& [root, pixels] : by_root) stats.emplace(root, build(pixels));
      bool changed = false;
      for (const auto& [key, count] : border) {
        const int a = merged.find(key.first), b = merged.find(key.second);
        if (a == b || count < 3) continue;
        const Region& ra = stats.at(a);
        const Region& rb = stats.at(b);
        for (const PaletteClass& k : palette_.classes) {
          if (k.colors.size() < 2) continue;
          auto colour_of = [&](const Region& g) {
            double best = 1e9;
            for (const auto& col : k.colors) best = std::min(best, colour_cost(g, col));
            return best;
          };
          if (colour_of(ra) > 2.0 || colour_of(rb) > 2.0) continue;
          std::vector<int> both = ra.pixels;
          both.insert(both.end(), rb.pixels.begin(), rb.pixels.end());
          if (!fits(build(both), k)) continue;
          merged.unite(a, b);
          changed = true;
          break;
        }
        if (changed) break;  // statistics are stale: recompute
      }
      if (!changed) break;
    }
  }

  // 5. Classify: each group of enough pixels takes the palette class of least colour and size cost.
  void classify() {
    std::vector<Region> final_regions;
    for (const auto& [root, pixels] : groups()) {
      if (static_cast<int>(pixels.size()) >= options_.min_pixels) final_regions.push_back(build(pixels));
    }
    for (Region& g : final_regions) {
      for (const Region& other : final_regions) {
        if (&other == &g) continue;
        const bool above = other.lo.z() > g.hi.z() - 0.015 && other.lo.z() < g.hi.z() + 0.015;
        const bool overlaps = other.lo.x() < g.hi.x() && other.hi.x() > g.lo.x() && other.lo.y() < g.hi.y() && other.hi.y() > g.lo.y();
        g.covered = g.covered || (above && overlaps);
      }
    }
    for (const Region& g : final_regions) {
      const std::vector<int>& pixels = g.pixels;
      double best = 1e18;
      const PaletteClass* cls = nullptr;
      for (const PaletteClass& k : palette_.classes) {
        const double total = class_colour_cost(g, k) + size_cost(g, k);
        if (total < best) {
          best = total;
          cls = &k;
        }
      }
      if (!cls || best > options_.max_cost || g.e2 < 0.004) {  // nothing fits, or a sliver (an edge-on surface)
        ++result.unknown;
        continue;
      }
      Segment s;
      s.cost = best;
      s.pixels = pixels;
      msg::Detection& d = s.detection;
      int u0 = w, v0 = h, u1 = -1, v1 = -1;
      for (const int pi : pixels) {
        const int u = pi % w, v = pi / w;
        u0 = std::min(u0, u);
        u1 = std::max(u1, u);
        v0 = std::min(v0, v);
        v1 = std::max(v1, v);
      }
      d.box = {static_cast<double>(u0), static_cast<double>(v0), static_cast<double>(u1 - u0 + 1), static_cast<double>(v1 - v0 + 1)};
      d.class_name = cls->name;
      d.score = std::exp(-best / 4.0);
      d.position_in_base = vision::to_msg(g.mean);
      d.has_position = true;
      d.extent_min = vision::to_msg(g.lo);
      d.extent_max = vision::to_msg(g.hi);
      d.depth = g.depth;
      d.pixels = static_cast<std::uint32_t>(pixels.size());
      if (!f.instance_mask.empty()) {
        std::map<std::uint16_t, int> votes;
        for (const int pi : pixels) ++votes[f.instance_mask[static_cast<std::size_t>(pi)]];
        const auto top = std::max_element(votes.begin(), votes.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
        if (top->first > 0 && top->first <= f.instance_names.size()) d.truth = f.instance_names[top->first - 1U];
      }
      result.segments.push_back(std::move(s));
    }
  }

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
  std::map<std::pair<int, int>, int> border;
  std::vector<int> boundary;
  std::vector<std::vector<std::pair<int, int>>> neighbours;
  UnionFind merged{0};
  std::vector<std::vector<int>> region_pixels;
};

}  // namespace

SegmentResult segment(const Palette& palette, const SegmentOptions& options, const msg::RgbdFrame& f) {
  thread_local Workspace ws;
  return Pass(f, palette, options, ws).run();
}

// denoise_frame as first written (before its speed-up): a selection over each gathered window.
void denoise_frame(const msg::RgbdFrame& in, msg::RgbdFrame& out) {
  const int w = static_cast<int>(in.intrinsics.width), h = static_cast<int>(in.intrinsics.height);
  const auto at = [w](int x, int y) { return static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x); };
  out.rgb.resize(in.rgb.size());
  out.depth.resize(in.depth.size());
  std::array<std::uint8_t, 9> c{};
  std::array<float, 25> d{};
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int ch = 0; ch < 3; ++ch) {
        int k = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            c[static_cast<std::size_t>(k++)] = in.rgb[3 * at(std::clamp(x + dx, 0, w - 1), std::clamp(y + dy, 0, h - 1)) + static_cast<std::size_t>(ch)];
          }
        }
        std::nth_element(c.begin(), c.begin() + 4, c.end());
        out.rgb[3 * at(x, y) + static_cast<std::size_t>(ch)] = c[4];
      }
      int valid = 0;
      for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          const float v = in.depth[at(xx, yy)];
          if (v > 0 && v < std::numeric_limits<float>::infinity()) d[static_cast<std::size_t>(valid++)] = v;
        }
      }
      if (valid < 6) {
        out.depth[at(x, y)] = 0.0F;
        continue;
      }
      std::nth_element(d.begin(), d.begin() + valid / 2, d.begin() + valid);
      out.depth[at(x, y)] = d[static_cast<std::size_t>(valid / 2)];
    }
  }
}

}  // namespace sgflow::detector::reference
