#include "palette_calibration.hpp"

#include "frame.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>

namespace sgflow::tools {

namespace {

std::uint64_t name_hash(const std::string& s) {  // FNV-1a: the same on every platform
  std::uint64_t h = 1469598103934665603ULL;
  for (const char ch : s) h = (h ^ static_cast<unsigned char>(ch)) * 1099511628211ULL;
  return h;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// k-means over colour samples, k-means++ initialisation; returns the centres and each sample's centre.
std::vector<Eigen::Vector3f> kmeans(const std::vector<Eigen::Vector3f>& x, int k, std::uint64_t seed, std::vector<int>& assign) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::Vector3f> c;
  c.push_back(x[std::uniform_int_distribution<std::size_t>(0, x.size() - 1)(rng)]);
  std::vector<double> d2(x.size());
  while (static_cast<int>(c.size()) < k) {
    double total = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      double best = 1e300;
      for (const auto& m : c) best = std::min(best, static_cast<double>((x[i] - m).squaredNorm()));
      d2[i] = best;
      total += best;
    }
    if (total <= 0) break;  // fewer distinct colours than k
    double r = std::uniform_real_distribution<double>(0.0, total)(rng);
    std::size_t pick = 0;
    for (; pick + 1 < x.size() && r > d2[pick]; ++pick) r -= d2[pick];
    c.push_back(x[pick]);
  }
  assign.assign(x.size(), 0);
  for (int it = 0; it < 30; ++it) {
    bool moved = false;
    for (std::size_t i = 0; i < x.size(); ++i) {
      int best = 0;
      for (int j = 1; j < static_cast<int>(c.size()); ++j) {
        if ((x[i] - c[static_cast<std::size_t>(j)]).squaredNorm() < (x[i] - c[static_cast<std::size_t>(best)]).squaredNorm()) best = j;
      }
      moved = moved || best != assign[i];
      assign[i] = best;
    }
    std::vector<Eigen::Vector3d> sum(c.size(), Eigen::Vector3d::Zero());
    std::vector<int> n(c.size(), 0);
    for (std::size_t i = 0; i < x.size(); ++i) {
      sum[static_cast<std::size_t>(assign[i])] += x[i].cast<double>();
      ++n[static_cast<std::size_t>(assign[i])];
    }
    for (std::size_t j = 0; j < c.size(); ++j) {
      if (n[j] > 0) c[j] = (sum[j] / n[j]).cast<float>();
    }
    if (!moved && it > 0) break;
  }
  return c;
}

}  // namespace

void observe_frame(const msg::RgbdFrame& frame, const std::map<std::string, std::string>& label_of, const std::map<std::string, bool>& at_rest,
                   const PaletteCalibration& options, std::map<std::string, ClassObservations>& into, SweepPoints& sweep) {
  const int w = static_cast<int>(frame.intrinsics.width), h = static_cast<int>(frame.intrinsics.height);
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (frame.instance_mask.size() != n || frame.rgb.size() != 3 * n || frame.depth.size() != n) {
    throw std::invalid_argument("palette calibration: a frame without an instance mask of its size (the simulator's evaluation frames have one)");
  }
  std::map<std::uint16_t, std::vector<int>> pixels;
  for (std::size_t i = 0; i < n; ++i) {
    if (frame.instance_mask[i] > 0) pixels[frame.instance_mask[i]].push_back(static_cast<int>(i));
  }
  const vision::CameraModel cam = vision::CameraModel::of(frame);
  for (const auto& [id, px] : pixels) {
    if (static_cast<int>(px.size()) < options.min_pixels || id > frame.instance_names.size()) continue;
    const auto label = label_of.find(frame.instance_names[id - 1U]);
    if (label == label_of.end()) continue;
    ClassObservations& obs = into[label->second];
    ++obs.views;
    // Colour: the lit pixels, evenly thinned.
    std::vector<int> lit;
    for (const int i : px) {
      const std::uint8_t* c = &frame.rgb[3 * static_cast<std::size_t>(i)];
      if (std::max({c[0], c[1], c[2]}) >= 30) lit.push_back(i);
    }
    const std::size_t stride = std::max<std::size_t>(1, lit.size() / static_cast<std::size_t>(std::max(1, options.samples_per_view)));
    for (std::size_t q = 0; q < lit.size(); q += stride) {
      const std::uint8_t* c = &frame.rgb[3 * static_cast<std::size_t>(lit[q])];
      obs.colours.emplace_back(c[0] / 255.0F, c[1] / 255.0F, c[2] / 255.0F);
    }
    // Points, for the size: only of an instance at rest.
    const std::string& name = frame.instance_names[id - 1U];
    const auto rest = at_rest.find(name);
    if (rest != at_rest.end() && !rest->second) continue;
    auto& [cls, pts] = sweep.of[name];
    cls = label->second;
    const std::size_t every = std::max<std::size_t>(1, px.size() / 1500);
    for (std::size_t q = 0; q < px.size(); q += every) {
      const int i = px[q];
      const float d = frame.depth[static_cast<std::size_t>(i)];
      if (d > 0 && std::isfinite(d)) pts.push_back(cam.backproject(i % w, i / w, d));
    }
  }
}

void finish_sweep(const SweepPoints& sweep, std::map<std::string, ClassObservations>& into) {
  for (const auto& [name, entry] : sweep.of) {
    const auto& [cls, pts] = entry;
    if (pts.size() < 30) continue;
    ClassObservations& obs = into[cls];
    std::vector<double> zs;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : pts) {
      zs.push_back(p.z());
      mean += p.head<2>();
    }
    mean /= static_cast<double>(pts.size());
    const double lo = quantile(zs, 0.02), hi = quantile(zs, 0.98);
    // An instance that reaches down to the table stands on it (the detector's rule: its foreground cut).
    obs.heights.push_back(hi - (lo < 0.010 ? 0.0 : lo));
    // The footprint's axes: those of the points' bounding rectangle of least area, over yaw 0..89
    // degrees in steps of 1 (on every k-th point, k = n / 2000, so 2000 to 3999 of them); its extents: the 2-98 % range of all the
    // points along them. The principal axes of the visible points (the top and one or two faces) lean
    // towards a box's diagonal: they measured the 0.32 x 0.40 m microwave 0.47 m long. (Trimmed ranges
    // would not do for choosing the axes: a turned rectangle loses its corners to the trim.)
    std::vector<Eigen::Vector2d> flat;
    const std::size_t step = std::max<std::size_t>(1, pts.size() / 2000);
    for (std::size_t q = 0; q < pts.size(); q += step) flat.push_back(pts[q].head<2>() - mean);
    double angle = 0, best = std::numeric_limits<double>::infinity();
    for (int deg = 0; deg < 90; ++deg) {
      const double t = deg * M_PI / 180.0, c = std::cos(t), sn = std::sin(t);
      double a_lo = 1e9, a_hi = -1e9, b_lo = 1e9, b_hi = -1e9;
      for (const auto& q : flat) {
        const double a = c * q.x() + sn * q.y(), b = -sn * q.x() + c * q.y();
        a_lo = std::min(a_lo, a);
        a_hi = std::max(a_hi, a);
        b_lo = std::min(b_lo, b);
        b_hi = std::max(b_hi, b);
      }
      if ((a_hi - a_lo) * (b_hi - b_lo) < best) {
        best = (a_hi - a_lo) * (b_hi - b_lo);
        angle = t;
      }
    }
    const Eigen::Vector2d ax(std::cos(angle), std::sin(angle)), ay(-std::sin(angle), std::cos(angle));
    std::vector<double> a, b;
    for (const auto& p : pts) {
      a.push_back(p.head<2>().dot(ax));
      b.push_back(p.head<2>().dot(ay));
    }
    const double ea = quantile(a, 0.98) - quantile(a, 0.02), eb = quantile(b, 0.98) - quantile(b, 0.02);
    obs.e1.push_back(std::max(ea, eb));
    obs.e2.push_back(std::min(ea, eb));
  }
}

detector::Palette calibrate_palette(const detector::Palette& classes, const std::map<std::string, ClassObservations>& seen,
                                    const PaletteCalibration& options, std::uint64_t seed, std::vector<std::string>* left_out) {
  detector::Palette out;
  out.file = "(calibrated)";
  for (const auto& k : classes.classes) {
    const auto it = seen.find(k.name);
    if (it == seen.end() || it->second.views < options.min_views || it->second.heights.empty() || it->second.e1.empty() || it->second.colours.empty()) {
      if (left_out) left_out->push_back(k.name);
      continue;
    }
    const ClassObservations& o = it->second;
    detector::PaletteClass c;
    c.name = k.name;
    c.top = k.top;
    c.parts = k.parts;
    const int colours = std::max<int>(1, static_cast<int>(k.colors.size()));
    std::vector<int> assign;
    // Clustered on what the detector compares, chromaticity, with a little of the log brightness so that
    // grey colours of one class (a microwave's light body and dark panel) still part; shading alone
    // moves a colour along the brightness axis only.
    std::vector<Eigen::Vector3f> features;
    features.reserve(o.colours.size());
    for (const auto& rgb : o.colours) {
      const float sum = std::max(rgb.sum(), 1e-3F);
      features.emplace_back(rgb.x() / sum, rgb.y() / sum, 0.1F * std::log(std::max(rgb.maxCoeff(), 1e-3F)));
    }
    (void)kmeans(features, colours, seed + name_hash(k.name) % 1000, assign);
    std::vector<Eigen::Vector3f> centres(static_cast<std::size_t>(colours), Eigen::Vector3f::Zero());
    {
      std::vector<int> n(centres.size(), 0);
      for (std::size_t i = 0; i < o.colours.size(); ++i) {
        centres[static_cast<std::size_t>(assign[i])] += o.colours[i];
        ++n[static_cast<std::size_t>(assign[i])];
      }
      for (std::size_t j = 0; j < centres.size(); ++j) centres[j] /= static_cast<float>(std::max(1, n[j]));
    }
    std::vector<int> count(centres.size(), 0);
    for (const int a : assign) ++count[static_cast<std::size_t>(a)];
    // Largest share first, as a class's main colour is listed first; a cluster left empty (fewer distinct
    // colours seen than the class has) is dropped.
    std::vector<std::size_t> order;
    for (std::size_t j = 0; j < centres.size(); ++j) {
      if (count[j] > 0) order.push_back(j);
    }
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return count[x] > count[y]; });
    detector::PaletteClass sorted = c;
    for (const std::size_t j : order) {
      std::vector<double> peaks;
      for (std::size_t i = 0; i < o.colours.size(); ++i) {
        if (assign[i] == static_cast<int>(j)) peaks.push_back(o.colours[i].maxCoeff());
      }
      const float top = std::max(centres[j].maxCoeff(), 1e-3F);
      const double target = std::min(1.0, quantile(peaks, 0.9) / 0.93);
      sorted.colors.push_back(centres[j] / top * static_cast<float>(target));
      if (!k.mix.empty() && order.size() > 1) sorted.mix.push_back(static_cast<double>(count[j]) / static_cast<double>(o.colours.size()));
    }
    sorted.size = Eigen::Vector3d(quantile(o.e1, 0.9), quantile(o.e2, 0.9), quantile(o.heights, 0.5));
    out.classes.push_back(std::move(sorted));
  }
  return out;
}

std::string palette_yaml(const detector::Palette& palette, const std::string& header) {
  std::string text = header + "classes:\n";
  char buf[256];
  for (const auto& k : palette.classes) {
    std::string colours;
    for (const auto& c : k.colors) {
      std::snprintf(buf, sizeof buf, "%s[%.3f, %.3f, %.3f]", colours.empty() ? "" : ", ", static_cast<double>(c.x()), static_cast<double>(c.y()),
                    static_cast<double>(c.z()));
      colours += buf;
    }
    std::string mix;
    for (const double m : k.mix) {
      std::snprintf(buf, sizeof buf, "%s%.3f", mix.empty() ? "" : ", ", m);
      mix += buf;
    }
    std::string parts;
    for (const auto& p : k.parts) {
      std::snprintf(buf, sizeof buf, "%s{name: %s, size: [%.3f, %.3f, %.3f], state: %s}", parts.empty() ? "" : ", ", p.name.c_str(), p.size.x(), p.size.y(),
                    p.size.z(), p.state.c_str());
      parts += buf;
    }
    const char* top = k.top == detector::PaletteClass::Top::kFlat ? "flat" : k.top == detector::PaletteClass::Top::kRound ? "round" : "any";
    std::snprintf(buf, sizeof buf, "size: [%.3f, %.3f, %.3f], top: %s", k.size.x(), k.size.y(), k.size.z(), top);
    text += "  - {name: " + k.name + ", colors: [" + colours + "], " + (mix.empty() ? "" : "mix: [" + mix + "], ") + buf +
            (parts.empty() ? "" : ", parts: [" + parts + "]") + "}\n";
  }
  return text;
}

}  // namespace sgflow::tools
