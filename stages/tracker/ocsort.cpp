#include "ocsort.hpp"

#include "assignment.hpp"
#include "frame.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <numbers>

namespace sgflow::tracker {

namespace {

using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat7 = Eigen::Matrix<double, 7, 7>;
using Vec4 = Eigen::Vector4d;

Vec4 to_z(const msg::Box2& b) { return {b.x + b.width / 2, b.y + b.height / 2, b.width * b.height, b.width / std::max(b.height, 1e-6)}; }

msg::Box2 to_box(const Vec7& x) {
  const double s = std::max(x[2], 1e-6), r = std::max(x[3], 1e-6);
  const double w = std::sqrt(s * r), h = s / w;
  return {x[0] - w / 2, x[1] - h / 2, w, h};
}

// SORT's constant-velocity Kalman filter over [u, v, s, r, u', v', s'].
struct Kalman {
  Vec7 x = Vec7::Zero();
  Mat7 P = Mat7::Identity();

  static const Mat7& F() {
    static const Mat7 f = [] {
      Mat7 m = Mat7::Identity();
      m(0, 4) = m(1, 5) = m(2, 6) = 1;
      return m;
    }();
    return f;
  }
  static const Mat7& Q() {
    static const Mat7 q = Eigen::Matrix<double, 7, 1>(1, 1, 1, 1, 0.01, 0.01, 1e-4).asDiagonal();
    return q;
  }
  explicit Kalman(const msg::Box2& b) {
    x.head<4>() = to_z(b);
    P = Eigen::Matrix<double, 7, 1>(10, 10, 10, 10, 1e4, 1e4, 1e4).asDiagonal();
  }
  Kalman() = default;
  void predict() {
    if (x[6] + x[2] <= 0) x[6] = 0;
    x = F() * x;
    P = F() * P * F().transpose() + Q();
  }
  void update(const msg::Box2& b) {
    const Eigen::Matrix<double, 4, 1> z = to_z(b);
    const Eigen::Matrix4d R = Eigen::Vector4d(1, 1, 10, 10).asDiagonal();
    const Eigen::Matrix<double, 4, 7> H = Eigen::Matrix<double, 4, 7>::Identity();
    const Eigen::Matrix4d S = H * P * H.transpose() + R;
    const Eigen::Matrix<double, 7, 4> K = P * H.transpose() * S.inverse();
    x += K * (z - H * x);
    P = (Mat7::Identity() - K * H) * P;
  }
};

// Centre of a box and the unit direction between two centres (OC-SORT's speed direction).
Eigen::Vector2d centre(const msg::Box2& b) { return {b.x + b.width / 2, b.y + b.height / 2}; }
Eigen::Vector2d direction(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  const Eigen::Vector2d d = to - from;
  const double n = d.norm();
  return n > 1e-6 ? Eigen::Vector2d(d / n) : Eigen::Vector2d::Zero();
}

struct TrackState {
  unsigned id = 0;
  std::string cls;
  Kalman kf;
  Kalman at_last_observation;  // ORU rewinds to it
  int time_since_update = 0;
  int hits = 0;
  std::vector<std::pair<int, Observation>> observations;  // (frame index, observation)
  Observation last;            // last observation (box warped to the current view)
  std::vector<float> embedding;
  Eigen::Vector3d position_sum = Eigen::Vector3d::Zero();
  int positions = 0;
  double t_start = 0, t_end = 0;
  msg::Detection latest;       // the detection it was last matched to
  std::map<std::string, int> truth_votes;
  std::set<std::string> attributes;  // every state its observations showed
  std::map<std::string, double> class_score;  // summed detection score per class (relabel_distance)
};

double cosine(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.empty() || a.size() != b.size()) return 0.0;
  double dot = 0;
  for (std::size_t k = 0; k < a.size(); ++k) dot += static_cast<double>(a[k]) * b[k];
  return dot;
}

// Moves a box by a pixel offset and scales it about its centre.
msg::Box2 warp(const msg::Box2& b, const Eigen::Vector2d& shift, double scale) {
  const Eigen::Vector2d c = centre(b) + shift;
  const double w = b.width * scale, h = b.height * scale;
  return {c.x() - w / 2, c.y() - h / 2, w, h};
}

}  // namespace

std::vector<float> colour_embedding(const msg::RgbdFrame& f, const msg::Box2& box) {
  const int w = static_cast<int>(f.intrinsics.width), h = static_cast<int>(f.intrinsics.height);
  if (f.rgb.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3) return {};
  constexpr int kHue = 8, kSat = 3, kVal = 2;
  std::vector<float> hist(kHue * kSat * kVal, 0.0F);
  const int u0 = std::max(0, static_cast<int>(box.x + box.width * 0.2)), u1 = std::min(w - 1, static_cast<int>(box.x + box.width * 0.8));
  const int v0 = std::max(0, static_cast<int>(box.y + box.height * 0.2)), v1 = std::min(h - 1, static_cast<int>(box.y + box.height * 0.8));
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const std::size_t i = 3 * (static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u));
      const float r = f.rgb[i] / 255.0F, g = f.rgb[i + 1] / 255.0F, b = f.rgb[i + 2] / 255.0F;
      const float mx = std::max({r, g, b}), mn = std::min({r, g, b});
      const float c = mx - mn;
      float hue = 0;
      if (c > 1e-6F) {
        if (mx == r) hue = std::fmod((g - b) / c + 6.0F, 6.0F);
        else if (mx == g) hue = (b - r) / c + 2.0F;
        else hue = (r - g) / c + 4.0F;
      }
      const float sat = mx > 1e-6F ? c / mx : 0.0F;
      const int hb = std::min(kHue - 1, static_cast<int>(hue / 6.0F * kHue));
      const int sb = std::min(kSat - 1, static_cast<int>(sat * kSat));
      const int vb = std::min(kVal - 1, static_cast<int>(mx * kVal));
      hist[static_cast<std::size_t>((hb * kSat + sb) * kVal + vb)] += 1.0F;
    }
  }
  float norm = 0;
  for (const float x : hist) norm += x * x;
  if (norm <= 0) return {};
  norm = std::sqrt(norm);
  for (float& x : hist) x /= norm;
  return hist;
}

struct OcSort::Impl {
  OcSortOptions o;
  std::vector<TrackState> tracks;    // alive
  std::vector<TrackState> finished;  // too old, kept for the report until reset()
  unsigned next_id = 1;
  int frame = 0;
  std::optional<vision::CameraModel> previous_camera;
  std::vector<std::pair<unsigned, int>> matches;

  // Direction of a track's motion from its observation delta_t frames back to its last one, in the
  // current view (3D observations re-projected when the camera is known).
  Eigen::Vector2d track_direction(const TrackState& t, const vision::CameraModel* cam) const {
    if (t.observations.size() < 2) return Eigen::Vector2d::Zero();
    const auto& lastp = t.observations.back();
    const std::pair<int, Observation>* prev = &t.observations.front();
    for (const auto& ob : t.observations) {
      if (ob.first <= lastp.first - o.delta_t) prev = &ob;
    }
    if (prev == &lastp) return Eigen::Vector2d::Zero();
    if (cam && o.camera_motion && prev->second.has_position && lastp.second.has_position) {
      const auto a = cam->project(prev->second.position), b = cam->project(lastp.second.position);
      if (a && b) return direction(a->head<2>(), b->head<2>());
    }
    return direction(centre(prev->second.box), centre(lastp.second.box));
  }

  void observe(TrackState& t, const msg::Detection& d, const std::vector<float>& emb, double time) {
    Observation ob;
    ob.box = d.box;
    ob.has_position = d.has_position;
    ob.position = vision::to_eigen(d.position_in_base);
    if (t.time_since_update > 1 && t.hits > 0) {
      // ORU: rewind to the last observation and update along the virtual trajectory to this one.
      Kalman kf = t.at_last_observation;
      const int gap = t.time_since_update;
      for (int k = 1; k <= gap; ++k) {
        const double a = static_cast<double>(k) / gap;
        const msg::Box2 v{t.last.box.x + a * (d.box.x - t.last.box.x), t.last.box.y + a * (d.box.y - t.last.box.y),
                          t.last.box.width + a * (d.box.width - t.last.box.width), t.last.box.height + a * (d.box.height - t.last.box.height)};
        kf.predict();
        kf.update(v);
      }
      t.kf = kf;
    } else if (t.hits > 0) {
      t.kf.update(d.box);
    }
    t.at_last_observation = t.kf;
    t.time_since_update = 0;
    ++t.hits;
    t.last = ob;
    t.observations.emplace_back(frame, ob);
    if (t.observations.size() > 64) t.observations.erase(t.observations.begin());
    if (d.has_position) {
      t.position_sum += ob.position;
      ++t.positions;
    }
    if (!emb.empty()) {
      if (t.embedding.empty()) {
        t.embedding = emb;
      } else if (d.score > o.score_floor) {
        // Deep OC-SORT's dynamic appearance: confident detections move the embedding more.
        const double trust = (d.score - o.score_floor) / (1.0 - o.score_floor);
        const double alpha = o.alpha_fixed + (1.0 - o.alpha_fixed) * (1.0 - trust);
        double n = 0;
        for (std::size_t k = 0; k < emb.size(); ++k) {
          t.embedding[k] = static_cast<float>(alpha * t.embedding[k] + (1.0 - alpha) * emb[k]);
          n += static_cast<double>(t.embedding[k]) * t.embedding[k];
        }
        n = std::sqrt(n);
        if (n > 0) {
          for (float& x : t.embedding) x = static_cast<float>(x / n);
        }
      }
    }
    t.t_end = time;
    t.latest = d;
    if (!d.truth.empty()) ++t.truth_votes[d.truth];
    t.attributes.insert(d.attributes.begin(), d.attributes.end());
    // With the relabel round on: the class of most summed score (the current one keeps a tie). Off, a
    // track keeps the class it started with, as before.
    if (o.relabel_distance > 0) {
      double& mine = t.class_score[d.class_name];
      mine += d.score;
      if (d.class_name != t.cls && mine > t.class_score[t.cls]) t.cls = d.class_name;
    }
  }

  TrackState create(const msg::Detection& d, const std::vector<float>& emb, double time) {
    TrackState t;
    t.id = next_id++;
    t.cls = d.class_name;
    t.kf = Kalman(d.box);
    t.t_start = time;
    t.time_since_update = 0;
    observe(t, d, emb, time);
    return t;
  }

  msg::Track report(const TrackState& t) const {
    msg::Track m;
    m.id = t.id;
    m.class_name = t.cls;
    m.t_start = t.t_start;
    m.t_end = t.t_end;
    if (t.positions > 0) m.position = vision::to_msg(t.position_sum / t.positions);
    m.visible = t.time_since_update == 0;
    m.box = m.visible ? t.latest.box : to_box(t.kf.x);
    m.score = t.latest.score;
    if (m.visible) {
      m.position_now = t.latest.position_in_base;
      m.extent_min = t.latest.extent_min;
      m.extent_max = t.latest.extent_max;
      m.depth = t.latest.depth;
    }
    m.observations = static_cast<std::uint32_t>(t.hits);
    m.attributes.assign(t.attributes.begin(), t.attributes.end());
    int best = 0;
    for (const auto& [name, votes] : t.truth_votes) {
      if (votes > best) {
        best = votes;
        m.truth = name;
      }
    }
    return m;
  }
};

OcSort::OcSort(OcSortOptions options) : impl_(std::make_unique<Impl>()) { impl_->o = options; }
OcSort::~OcSort() = default;
OcSort::OcSort(OcSort&&) noexcept = default;
OcSort& OcSort::operator=(OcSort&&) noexcept = default;

void OcSort::reset() {
  impl_->tracks.clear();
  impl_->finished.clear();
  impl_->previous_camera.reset();
  impl_->matches.clear();
  impl_->next_id = 1;  // afresh, as a new tracker: ids and frame indices restart (E-RGCN's f_i reads the id)
  impl_->frame = 0;
}

const std::vector<std::pair<unsigned, int>>& OcSort::last_matches() const { return impl_->matches; }

std::vector<msg::Track> OcSort::update(const std::vector<msg::Detection>& dets, const std::vector<std::vector<float>>& embeddings,
                                       const vision::CameraModel* camera, double time) {
  Impl& m = *impl_;
  const OcSortOptions& o = m.o;
  ++m.frame;
  const std::vector<float> none;
  auto emb_of = [&](std::size_t j) -> const std::vector<float>& { return j < embeddings.size() ? embeddings[j] : none; };

  // Camera-motion compensation, then prediction.
  for (TrackState& t : m.tracks) {
    if (camera && o.camera_motion && m.previous_camera && t.positions > 0) {
      const Eigen::Vector3d p = t.position_sum / t.positions;
      const auto before = m.previous_camera->project(p), after = camera->project(p);
      if (before && after) {
        const Eigen::Vector2d shift = after->head<2>() - before->head<2>();
        const double scale = before->z() / after->z();
        auto move = [&](Kalman& kf) {
          kf.x[0] += shift.x();
          kf.x[1] += shift.y();
          kf.x[2] *= scale * scale;
          kf.x.tail<3>().setZero();  // the objects stand still while the camera moves
        };
        move(t.kf);
        move(t.at_last_observation);
        t.last.box = warp(t.last.box, shift, scale);
      }
    }
    t.kf.predict();
    ++t.time_since_update;
  }
  if (camera) m.previous_camera = *camera;

  const int nt = static_cast<int>(m.tracks.size()), nd = static_cast<int>(dets.size());
  std::vector<int> det_track(static_cast<std::size_t>(nd), -1);
  std::vector<char> track_used(static_cast<std::size_t>(nt), 0);
  auto gated = [&](int ti, int dj) {
    return o.class_gated && m.tracks[static_cast<std::size_t>(ti)].cls != dets[static_cast<std::size_t>(dj)].class_name;
  };

  // First round: IoU with the predictions + momentum + appearance.
  if (nt > 0 && nd > 0) {
    std::vector<double> benefit(static_cast<std::size_t>(nt) * static_cast<std::size_t>(nd), -1e9);
    std::vector<double> ious(benefit.size(), 0.0);
    for (int i = 0; i < nt; ++i) {
      const TrackState& t = m.tracks[static_cast<std::size_t>(i)];
      const msg::Box2 pred = to_box(t.kf.x);
      const Eigen::Vector2d dir = m.track_direction(t, camera);
      for (int j = 0; j < nd; ++j) {
        if (gated(i, j)) continue;
        const msg::Detection& d = dets[static_cast<std::size_t>(j)];
        const double iou = vision::iou(pred, d.box);
        double b = iou;
        if (dir.squaredNorm() > 0) {
          const Eigen::Vector2d to_det = direction(centre(t.last.box), centre(d.box));
          if (to_det.squaredNorm() > 0) {
            const double angle = std::acos(std::clamp(dir.dot(to_det), -1.0, 1.0));
            b += o.inertia * (std::numbers::pi / 2 - angle) / std::numbers::pi * d.score;
          }
        }
        if (o.appearance_weight > 0) b += o.appearance_weight * cosine(t.embedding, emb_of(static_cast<std::size_t>(j)));
        benefit[static_cast<std::size_t>(i) * static_cast<std::size_t>(nd) + static_cast<std::size_t>(j)] = b;
        ious[static_cast<std::size_t>(i) * static_cast<std::size_t>(nd) + static_cast<std::size_t>(j)] = iou;
      }
    }
    const std::vector<int> match = vision::max_benefit_matching(benefit, nt, nd, -1e8);
    for (int i = 0; i < nt; ++i) {
      const int j = match[static_cast<std::size_t>(i)];
      if (j < 0 || ious[static_cast<std::size_t>(i) * static_cast<std::size_t>(nd) + static_cast<std::size_t>(j)] < o.iou_threshold) continue;
      det_track[static_cast<std::size_t>(j)] = i;
      track_used[static_cast<std::size_t>(i)] = 1;
    }
  }

  // Second round (OCR): what is left against the tracks' last observations.
  std::vector<int> lt, ld;
  for (int i = 0; i < nt; ++i) {
    if (!track_used[static_cast<std::size_t>(i)]) lt.push_back(i);
  }
  for (int j = 0; j < nd; ++j) {
    if (det_track[static_cast<std::size_t>(j)] < 0) ld.push_back(j);
  }
  if (!lt.empty() && !ld.empty()) {
    std::vector<double> benefit(lt.size() * ld.size(), 0.0);
    for (std::size_t a = 0; a < lt.size(); ++a) {
      for (std::size_t b = 0; b < ld.size(); ++b) {
        if (gated(lt[a], ld[b])) continue;
        benefit[a * ld.size() + b] = vision::iou(m.tracks[static_cast<std::size_t>(lt[a])].last.box, dets[static_cast<std::size_t>(ld[b])].box);
      }
    }
    const std::vector<int> match = vision::max_benefit_matching(benefit, static_cast<int>(lt.size()), static_cast<int>(ld.size()), o.iou_threshold - 1e-12);
    for (std::size_t a = 0; a < lt.size(); ++a) {
      const int b = match[a];
      if (b < 0) continue;
      det_track[static_cast<std::size_t>(ld[static_cast<std::size_t>(b)])] = lt[a];
      track_used[static_cast<std::size_t>(lt[a])] = 1;
    }
  }

  // Third round: one object taken for another class in this view. A detection still left over joins the
  // nearest left-over track of another class whose 3D position lies within relabel_distance of it (and
  // whose box it overlaps), so the object keeps one track instead of gaining one per class.
  if (o.class_gated && o.relabel_distance > 0) {
    for (int j = 0; j < nd; ++j) {
      const msg::Detection& d = dets[static_cast<std::size_t>(j)];
      if (det_track[static_cast<std::size_t>(j)] >= 0 || !d.has_position) continue;
      int best = -1;
      double nearest = o.relabel_distance;
      for (int i = 0; i < nt; ++i) {
        const TrackState& t = m.tracks[static_cast<std::size_t>(i)];
        if (track_used[static_cast<std::size_t>(i)] || t.cls == d.class_name || t.positions == 0) continue;
        const double dist = (t.position_sum / t.positions - vision::to_eigen(d.position_in_base)).norm();
        // Of one size too: a kiwi in a bowl has the bowl's centre, not its extent.
        const auto span = [](const msg::Detection& x) {
          return std::max({x.extent_max.x - x.extent_min.x, x.extent_max.y - x.extent_min.y, x.extent_max.z - x.extent_min.z, 1e-3});
        };
        const double ratio = span(d) / span(t.latest);
        if (dist <= nearest && ratio <= 1.5 && ratio >= 1 / 1.5 && vision::iou(t.last.box, d.box) >= 0.5) {
          nearest = dist;
          best = i;
        }
      }
      if (best < 0) continue;
      det_track[static_cast<std::size_t>(j)] = best;
      track_used[static_cast<std::size_t>(best)] = 1;
    }
  }

  m.matches.clear();
  for (int j = 0; j < nd; ++j) {
    const int i = det_track[static_cast<std::size_t>(j)];
    if (i >= 0) {
      m.observe(m.tracks[static_cast<std::size_t>(i)], dets[static_cast<std::size_t>(j)], emb_of(static_cast<std::size_t>(j)), time);
      m.matches.emplace_back(m.tracks[static_cast<std::size_t>(i)].id, j);
    }
  }
  for (int j = 0; j < nd; ++j) {
    if (det_track[static_cast<std::size_t>(j)] >= 0) continue;
    m.tracks.push_back(m.create(dets[static_cast<std::size_t>(j)], emb_of(static_cast<std::size_t>(j)), time));
    m.matches.emplace_back(m.tracks.back().id, j);
  }
  // Retire tracks lost for too long.
  for (auto it = m.tracks.begin(); it != m.tracks.end();) {
    if (it->time_since_update > o.max_age) {
      m.finished.push_back(std::move(*it));
      it = m.tracks.erase(it);
    } else {
      ++it;
    }
  }

  std::vector<msg::Track> out;
  for (const auto* list : {&m.finished, &m.tracks}) {
    for (const TrackState& t : *list) {
      if (t.hits >= o.min_hits) out.push_back(m.report(t));
    }
  }
  std::sort(out.begin(), out.end(), [](const msg::Track& a, const msg::Track& b) { return a.id < b.id; });
  // Only matched tracks that are reported count as matches.
  std::erase_if(m.matches, [&](const auto& mt) {
    return std::none_of(out.begin(), out.end(), [&](const msg::Track& t) { return t.id == mt.first && t.visible; });
  });
  return out;
}

}  // namespace sgflow::tracker
