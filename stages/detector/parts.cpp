#include "parts.hpp"

#include "frame.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace sgflow::detector {

namespace {

constexpr double kMargin = 0.025;     // metres around the body's footprint: a closed door, its handle, noise
constexpr double kCell = 0.01;        // grid of the footprint search
constexpr int kYawSteps = 36;         // 5 degree steps over half a turn (a rectangle repeats after it)
constexpr std::size_t kSamples = 3000;

struct Points {
  std::vector<Eigen::Vector3d> p;
  std::vector<int> pixel;
  std::vector<float> depth;
};

Points points_of(const msg::RgbdFrame& f, const vision::CameraModel& cam, const std::vector<int>& pixels) {
  Points out;
  out.p.reserve(pixels.size());
  for (const int pi : pixels) {
    const float d = f.depth[static_cast<std::size_t>(pi)];
    if (!(d > 0.0F) || !std::isfinite(d)) continue;
    out.p.push_back(cam.backproject(pi % cam.width, pi / cam.width, d));
    out.pixel.push_back(pi);
    out.depth.push_back(d);
  }
  return out;
}

// The value at rank floor(share * (n - 1)) of v (v is reordered).
double rank_of(std::vector<double>& v, double share) {
  const auto k = static_cast<std::size_t>(share * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

struct Slab {
  double e1 = 0, e2 = 0, height = 0;  // robust principal horizontal extents and height
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
};

// Robust (1.5 to 98.5 percentile) extents along the principal horizontal axes, and in z.
Slab slab_of(const std::vector<Eigen::Vector3d>& p, const std::vector<std::size_t>& which) {
  Slab s;
  if (which.size() < 3) return s;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto i : which) mean += p[i].head<2>();
  mean /= static_cast<double>(which.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto i : which) {
    const Eigen::Vector2d d = p[i].head<2>() - mean;
    cov += d * d.transpose();
  }
  const double angle = 0.5 * std::atan2(2 * cov(0, 1), cov(0, 0) - cov(1, 1));
  const Eigen::Vector2d ax(std::cos(angle), std::sin(angle)), ay(-std::sin(angle), std::cos(angle));
  std::vector<double> a, b, z;
  a.reserve(which.size());
  b.reserve(which.size());
  z.reserve(which.size());
  for (const auto i : which) {
    a.push_back(p[i].head<2>().dot(ax));
    b.push_back(p[i].head<2>().dot(ay));
    z.push_back(p[i].z());
  }
  const double a0 = rank_of(a, 0.015), a1 = rank_of(a, 0.985), b0 = rank_of(b, 0.015), b1 = rank_of(b, 0.985);
  s.e1 = std::max(a1 - a0, b1 - b0);
  s.e2 = std::min(a1 - a0, b1 - b0);
  s.height = rank_of(z, 0.985) - rank_of(z, 0.015);
  s.centre = mean;
  return s;
}

bool fits_part(const Slab& s, const PaletteClass::Part& q) {
  return s.e2 <= q.size.y() + kMargin && s.e1 >= 0.3 * q.size.x() && s.e1 <= 1.2 * q.size.x() + 0.02 && s.height <= 1.2 * q.size.z() + 0.02;
}

// Which points lie inside the body's footprint (size x by y, plus the margin). The guides are the points
// of the body's top face (within `band` of the segment's top: 3/8 of the height the class stands above its
// parts, 3 mm for the microwave, whose door's upper edge is 4 mm below its top) when it shows enough of
// them: the top covers the footprint and nothing else does, while all the points together
// favour the surfaces facing the camera (an open door) over a top seen at a grazing angle. Per yaw (5
// degree steps) the footprint goes where it holds the most guides; of the yaws whose placement holds at
// least 97 % of the most any holds, the one holding the most of all the points wins (the body's walls).
std::vector<char> inside_body(const std::vector<Eigen::Vector3d>& all, const Eigen::Vector3d& size, double band) {
  const double A = size.x() + 2 * kMargin, B = size.y() + 2 * kMargin;
  std::vector<double> z;
  z.reserve(all.size());
  for (const auto& q : all) z.push_back(q.z());
  const double top = rank_of(z, 0.985);
  std::vector<Eigen::Vector3d> p;
  for (const auto& q : all) {
    if (q.z() >= top - band) p.push_back(q);
  }
  if (p.size() < 200) p = all;
  struct Placement {
    int guides = -1;
    double yaw = 0, a = 0, b = 0;
  };
  std::vector<Placement> per_yaw;
  const std::size_t stride = std::max<std::size_t>(1, p.size() / kSamples);
  std::vector<int> grid;
  for (int step = 0; step < kYawSteps; ++step) {
    const double yaw = std::numbers::pi * step / kYawSteps, c = std::cos(yaw), s = std::sin(yaw);
    double amin = 1e9, amax = -1e9, bmin = 1e9, bmax = -1e9;
    for (std::size_t i = 0; i < p.size(); i += stride) {
      const double a = c * p[i].x() + s * p[i].y(), b = -s * p[i].x() + c * p[i].y();
      amin = std::min(amin, a);
      amax = std::max(amax, a);
      bmin = std::min(bmin, b);
      bmax = std::max(bmax, b);
    }
    if (!(amax - amin <= 4.0) || !(bmax - bmin <= 4.0)) continue;  // over 4 m (or not finite): not one object
    const int na = static_cast<int>((amax - amin) / kCell) + 1, nb = static_cast<int>((bmax - bmin) / kCell) + 1;
    // Prefix sums of the counts per cell: grid[(ia + 1) * (nb + 1) + ib + 1] = guides in cells [0, ia] x [0, ib].
    grid.assign(static_cast<std::size_t>((na + 1) * (nb + 1)), 0);
    for (std::size_t i = 0; i < p.size(); i += stride) {
      const double a = c * p[i].x() + s * p[i].y(), b = -s * p[i].x() + c * p[i].y();
      const int ia = std::min(na - 1, static_cast<int>((a - amin) / kCell)), ib = std::min(nb - 1, static_cast<int>((b - bmin) / kCell));
      ++grid[static_cast<std::size_t>((ia + 1) * (nb + 1) + ib + 1)];
    }
    const auto at = [&](int x, int y) -> int& { return grid[static_cast<std::size_t>(x * (nb + 1) + y)]; };
    for (int ia = 1; ia <= na; ++ia) {
      for (int ib = 1; ib <= nb; ++ib) at(ia, ib) += at(ia - 1, ib) + at(ia, ib - 1) - at(ia - 1, ib - 1);
    }
    const int ra = std::min(na, static_cast<int>(A / kCell)), rb = std::min(nb, static_cast<int>(B / kCell));
    Placement best;
    for (int ia = 0; ia + ra <= na; ++ia) {
      for (int ib = 0; ib + rb <= nb; ++ib) {
        const int n = at(ia + ra, ib + rb) - at(ia, ib + rb) - at(ia + ra, ib) + at(ia, ib);
        // Centred on the cells it covers.
        if (n > best.guides) best = {n, yaw, amin + (ia + 0.5 * ra) * kCell - 0.5 * A, bmin + (ib + 0.5 * rb) * kCell - 0.5 * B};
      }
    }
    if (best.guides >= 0) per_yaw.push_back(best);
  }
  std::vector<char> in(all.size(), 1);
  if (per_yaw.empty()) return in;
  int most = 0;
  for (const auto& c : per_yaw) most = std::max(most, c.guides);
  const auto inside = [&](const Placement& f, const Eigen::Vector3d& q) {
    const double c = std::cos(f.yaw), s = std::sin(f.yaw);
    const double a = c * q.x() + s * q.y(), b = -s * q.x() + c * q.y();
    return a >= f.a && a <= f.a + A && b >= f.b && b <= f.b + B;
  };
  const std::size_t all_stride = std::max<std::size_t>(1, all.size() / kSamples);
  const Placement* chosen = nullptr;
  int chosen_count = -1;
  for (const auto& f : per_yaw) {
    if (f.guides < 0.97 * most) continue;
    int n = 0;
    for (std::size_t i = 0; i < all.size(); i += all_stride) n += inside(f, all[i]) ? 1 : 0;
    if (n > chosen_count) {
      chosen_count = n;
      chosen = &f;
    }
  }
  for (std::size_t i = 0; i < all.size(); ++i) in[i] = inside(*chosen, all[i]) ? 1 : 0;
  return in;
}

// The detection's geometry from the points kept (as detector.segment computes it: mean, 1.5 and 98.5
// percentile bounds, median depth, pixel box).
void recompute(msg::Detection& d, Segment& seg, const Points& pts, const std::vector<char>& keep, int width) {
  std::vector<double> x, y, z, dep;
  std::vector<int> pixels;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int u0 = std::numeric_limits<int>::max(), v0 = u0, u1 = -1, v1 = -1;
  for (std::size_t i = 0; i < pts.p.size(); ++i) {
    if (!keep[i]) continue;
    x.push_back(pts.p[i].x());
    y.push_back(pts.p[i].y());
    z.push_back(pts.p[i].z());
    dep.push_back(pts.depth[i]);
    mean += pts.p[i];
    const int pi = pts.pixel[i];
    pixels.push_back(pi);
    u0 = std::min(u0, pi % width);
    u1 = std::max(u1, pi % width);
    v0 = std::min(v0, pi / width);
    v1 = std::max(v1, pi / width);
  }
  mean /= static_cast<double>(x.size());
  d.position_in_base = vision::to_msg(mean);
  d.extent_min = {rank_of(x, 0.015), rank_of(y, 0.015), rank_of(z, 0.015)};
  d.extent_max = {rank_of(x, 0.985), rank_of(y, 0.985), rank_of(z, 0.985)};
  d.depth = rank_of(dep, 0.5);
  d.box = {static_cast<double>(u0), static_cast<double>(v0), static_cast<double>(u1 - u0 + 1), static_cast<double>(v1 - v0 + 1)};
  d.pixels = static_cast<std::uint32_t>(pixels.size());
  seg.pixels = std::move(pixels);
}

void add_state(msg::Detection& d, const std::string& state) {
  if (std::find(d.attributes.begin(), d.attributes.end(), state) == d.attributes.end()) d.attributes.push_back(state);
  std::sort(d.attributes.begin(), d.attributes.end());
}

}  // namespace

PartsReport resolve_parts(const msg::RgbdFrame& frame, const Palette& palette, SegmentResult& result) {
  PartsReport report;
  const vision::CameraModel cam = vision::CameraModel::of(frame);
  struct Alone {
    std::size_t segment;
    const PaletteClass::Part* part;
    Eigen::Vector2d centre;
  };
  std::vector<Alone> alone;
  for (std::size_t k = 0; k < result.segments.size(); ++k) {
    Segment& seg = result.segments[k];
    const auto cls = std::find_if(palette.classes.begin(), palette.classes.end(), [&](const PaletteClass& c) { return c.name == seg.detection.class_name; });
    if (cls == palette.classes.end() || cls->parts.empty()) continue;
    const Points pts = points_of(frame, cam, seg.pixels);
    if (pts.p.size() < 30) continue;
    std::vector<std::size_t> all(pts.p.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    const Slab whole = slab_of(pts.p, all);
    const double body_thin = std::min(cls->size.x(), cls->size.y());
    const PaletteClass::Part* part_alone = nullptr;
    for (const auto& q : cls->parts) {
      if (body_thin > 2 * (q.size.y() + kMargin) && fits_part(whole, q)) {
        part_alone = &q;
        break;
      }
    }
    if (part_alone) {
      alone.push_back({k, part_alone, whole.centre});
      continue;
    }
    double gap = cls->size.z();
    for (const auto& q : cls->parts) gap = std::min(gap, cls->size.z() - q.size.z());
    const std::vector<char> in = inside_body(pts.p, cls->size, std::max(0.001, 0.375 * gap));
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < in.size(); ++i) {
      if (!in[i]) out.push_back(i);
    }
    if (out.size() < std::max<std::size_t>(40, pts.p.size() / 33) || pts.p.size() - out.size() < 30) continue;
    const Slab rest = slab_of(pts.p, out);
    for (const auto& q : cls->parts) {
      if (!fits_part(rest, q)) continue;
      recompute(seg.detection, seg, pts, in, cam.width);
      add_state(seg.detection, q.state);
      ++report.split;
      break;
    }
  }
  // A part alone gives its state to the nearest detection of its class within the part's width of it.
  std::vector<char> drop(result.segments.size(), 0);
  for (const Alone& a : alone) drop[a.segment] = 1;
  for (const Alone& a : alone) {
    const std::string& cls = result.segments[a.segment].detection.class_name;
    msg::Detection* owner = nullptr;
    double nearest = a.part->size.x() + 0.05;
    for (std::size_t k = 0; k < result.segments.size(); ++k) {
      msg::Detection& d = result.segments[k].detection;
      if (drop[k] || d.class_name != cls) continue;
      const double dx = std::max({d.extent_min.x - a.centre.x(), 0.0, a.centre.x() - d.extent_max.x});
      const double dy = std::max({d.extent_min.y - a.centre.y(), 0.0, a.centre.y() - d.extent_max.y});
      if (std::hypot(dx, dy) <= nearest) {
        nearest = std::hypot(dx, dy);
        owner = &d;
      }
    }
    if (owner) {
      add_state(*owner, a.part->state);
      ++report.detached;
    } else {
      // No body of its class near it: perhaps not a part at all (a side face seen without its top, a body
      // cut by the image's edge or an occluder), so it stays the object it was classified as.
      drop[a.segment] = 0;
      ++report.orphans;
    }
  }
  std::size_t kept = 0;
  for (std::size_t k = 0; k < result.segments.size(); ++k) {
    if (drop[k]) continue;
    if (kept != k) result.segments[kept] = std::move(result.segments[k]);
    ++kept;
  }
  result.segments.resize(kept);
  return report;
}

}  // namespace sgflow::detector
