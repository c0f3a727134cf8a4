#include "mot_metrics.hpp"

#include "assignment.hpp"
#include "frame.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace sgflow::tracker {

namespace {

// Dense ids 0..n-1 for the ids that occur.
struct IdMap {
  std::map<int, int> index;
  int of(int id) { return index.emplace(id, static_cast<int>(index.size())).first->second; }
  [[nodiscard]] int size() const { return static_cast<int>(index.size()); }
};

std::vector<double> iou_matrix(const std::vector<MotBox>& a, const std::vector<MotBox>& b) {
  std::vector<double> m(a.size() * b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = 0; j < b.size(); ++j) m[i * b.size() + j] = vision::iou(a[i].box, b[j].box);
  }
  return m;
}

}  // namespace

MotScores evaluate_mot(const std::vector<MotFrame>& seq) {
  MotScores s;
  s.frames = static_cast<int>(seq.size());
  IdMap gt_ids, tr_ids;
  std::vector<std::vector<int>> g(seq.size()), t(seq.size());
  for (std::size_t f = 0; f < seq.size(); ++f) {
    for (const auto& b : seq[f].truth) g[f].push_back(gt_ids.of(b.id));
    for (const auto& b : seq[f].tracks) t[f].push_back(tr_ids.of(b.id));
    s.truth += static_cast<int>(seq[f].truth.size());
    s.predictions += static_cast<int>(seq[f].tracks.size());
  }
  const int ng = gt_ids.size(), nt = tr_ids.size();
  std::vector<std::vector<double>> sim(seq.size());
  for (std::size_t f = 0; f < seq.size(); ++f) sim[f] = iou_matrix(seq[f].truth, seq[f].tracks);
  constexpr double kThreshold = 0.5, kEps = 1e-9;

  // CLEAR MOT.
  {
    std::vector<int> prev_match(static_cast<std::size_t>(ng), -1);   // tracker matched in the previous frame
    std::vector<int> last_match(static_cast<std::size_t>(ng), -1);   // last tracker ever matched
    double motp_sum = 0;
    for (std::size_t f = 0; f < seq.size(); ++f) {
      const int a = static_cast<int>(g[f].size()), b = static_cast<int>(t[f].size());
      std::vector<double> score(sim[f].size());
      for (int i = 0; i < a; ++i) {
        for (int j = 0; j < b; ++j) {
          const double v = sim[f][static_cast<std::size_t>(i * b + j)];
          const bool continues = prev_match[static_cast<std::size_t>(g[f][static_cast<std::size_t>(i)])] == t[f][static_cast<std::size_t>(j)];
          score[static_cast<std::size_t>(i * b + j)] = v >= kThreshold - kEps ? 1000.0 * (continues ? 1 : 0) + v : 0.0;
        }
      }
      const std::vector<int> m = vision::max_benefit_matching(score, a, b, 0.0);
      std::vector<int> now(static_cast<std::size_t>(ng), -1);
      int tp = 0;
      for (int i = 0; i < a; ++i) {
        const int j = m[static_cast<std::size_t>(i)];
        if (j < 0) continue;
        const int gi = g[f][static_cast<std::size_t>(i)], tj = t[f][static_cast<std::size_t>(j)];
        ++tp;
        motp_sum += sim[f][static_cast<std::size_t>(i * b + j)];
        if (last_match[static_cast<std::size_t>(gi)] >= 0 && last_match[static_cast<std::size_t>(gi)] != tj) ++s.id_switches;
        last_match[static_cast<std::size_t>(gi)] = tj;
        now[static_cast<std::size_t>(gi)] = tj;
      }
      prev_match = now;
      s.tp += tp;
      s.fn += a - tp;
      s.fp += b - tp;
    }
    s.mota = (s.tp - s.fp - s.id_switches) / std::max(1.0, static_cast<double>(s.tp + s.fn));
    s.motp = s.tp > 0 ? motp_sum / s.tp : 0.0;
  }

  // Identity.
  {
    std::vector<double> overlap(static_cast<std::size_t>(ng) * static_cast<std::size_t>(nt), 0.0);
    for (std::size_t f = 0; f < seq.size(); ++f) {
      const int b = static_cast<int>(t[f].size());
      for (std::size_t i = 0; i < g[f].size(); ++i) {
        for (int j = 0; j < b; ++j) {
          if (sim[f][i * static_cast<std::size_t>(b) + static_cast<std::size_t>(j)] >= kThreshold - kEps) {
            overlap[static_cast<std::size_t>(g[f][i]) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(t[f][static_cast<std::size_t>(j)])] += 1;
          }
        }
      }
    }
    const std::vector<int> m = vision::max_benefit_matching(overlap, ng, nt, 0.0);
    double idtp = 0;
    for (int i = 0; i < ng; ++i) {
      if (m[static_cast<std::size_t>(i)] >= 0) idtp += overlap[static_cast<std::size_t>(i) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(m[static_cast<std::size_t>(i)])];
    }
    const double idfn = s.truth - idtp, idfp = s.predictions - idtp;
    s.idf1 = idtp / std::max(1.0, idtp + 0.5 * idfp + 0.5 * idfn);
    s.idp = idtp / std::max(1.0, idtp + idfp);
    s.idr = idtp / std::max(1.0, idtp + idfn);
  }

  // HOTA.
  {
    std::vector<double> potential(static_cast<std::size_t>(ng) * static_cast<std::size_t>(nt), 0.0);
    std::vector<double> gt_count(static_cast<std::size_t>(ng), 0.0), tr_count(static_cast<std::size_t>(nt), 0.0);
    for (std::size_t f = 0; f < seq.size(); ++f) {
      const std::size_t a = g[f].size(), b = t[f].size();
      std::vector<double> row(a, 0.0), col(b, 0.0);
      for (std::size_t i = 0; i < a; ++i) {
        for (std::size_t j = 0; j < b; ++j) {
          row[i] += sim[f][i * b + j];
          col[j] += sim[f][i * b + j];
        }
      }
      for (std::size_t i = 0; i < a; ++i) {
        for (std::size_t j = 0; j < b; ++j) {
          const double denom = row[i] + col[j] - sim[f][i * b + j];
          if (denom > kEps) {
            potential[static_cast<std::size_t>(g[f][i]) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(t[f][j])] += sim[f][i * b + j] / denom;
          }
        }
      }
      for (const int i : g[f]) gt_count[static_cast<std::size_t>(i)] += 1;
      for (const int j : t[f]) tr_count[static_cast<std::size_t>(j)] += 1;
    }
    std::vector<double> global(potential.size(), 0.0);
    for (int i = 0; i < ng; ++i) {
      for (int j = 0; j < nt; ++j) {
        const std::size_t k = static_cast<std::size_t>(i) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(j);
        global[k] = potential[k] / (gt_count[static_cast<std::size_t>(i)] + tr_count[static_cast<std::size_t>(j)] - potential[k]);
      }
    }
    constexpr int kAlphas = 19;
    std::vector<double> tp(kAlphas, 0), fn(kAlphas, 0), fp(kAlphas, 0), loc(kAlphas, 0);
    std::vector<std::vector<double>> matches(kAlphas, std::vector<double>(potential.size(), 0.0));
    for (std::size_t f = 0; f < seq.size(); ++f) {
      const std::size_t a = g[f].size(), b = t[f].size();
      if (a == 0 || b == 0) {
        for (int k = 0; k < kAlphas; ++k) {
          fn[static_cast<std::size_t>(k)] += static_cast<double>(a);
          fp[static_cast<std::size_t>(k)] += static_cast<double>(b);
        }
        continue;
      }
      std::vector<double> score(a * b);
      for (std::size_t i = 0; i < a; ++i) {
        for (std::size_t j = 0; j < b; ++j) {
          score[i * b + j] = global[static_cast<std::size_t>(g[f][i]) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(t[f][j])] * sim[f][i * b + j];
        }
      }
      // TrackEval matches every pair the assignment picks, then keeps those above each alpha.
      const std::vector<int> m = vision::min_cost_assignment([&] {
        std::vector<double> c(score.size());
        for (std::size_t k = 0; k < score.size(); ++k) c[k] = -score[k];
        return c;
      }(), static_cast<int>(a), static_cast<int>(b));
      for (int k = 0; k < kAlphas; ++k) {
        const double alpha = 0.05 * (k + 1);
        int n = 0;
        for (std::size_t i = 0; i < a; ++i) {
          const int j = m[i];
          if (j < 0) continue;
          const double v = sim[f][i * b + static_cast<std::size_t>(j)];
          if (v < alpha - kEps || score[i * b + static_cast<std::size_t>(j)] <= 0) continue;
          ++n;
          loc[static_cast<std::size_t>(k)] += v;
          matches[static_cast<std::size_t>(k)][static_cast<std::size_t>(g[f][i]) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(t[f][static_cast<std::size_t>(j)])] += 1;
        }
        tp[static_cast<std::size_t>(k)] += n;
        fn[static_cast<std::size_t>(k)] += static_cast<double>(a) - n;
        fp[static_cast<std::size_t>(k)] += static_cast<double>(b) - n;
      }
    }
    for (int k = 0; k < kAlphas; ++k) {
      const auto K = static_cast<std::size_t>(k);
      double ass = 0;
      for (int i = 0; i < ng; ++i) {
        for (int j = 0; j < nt; ++j) {
          const std::size_t q = static_cast<std::size_t>(i) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(j);
          const double mc = matches[K][q];
          if (mc <= 0) continue;
          ass += mc * mc / std::max(1.0, gt_count[static_cast<std::size_t>(i)] + tr_count[static_cast<std::size_t>(j)] - mc);
        }
      }
      const double assa = ass / std::max(1.0, tp[K]);
      const double deta = tp[K] / std::max(1.0, tp[K] + fn[K] + fp[K]);
      const double hota = std::sqrt(deta * assa);
      s.hota_alpha.push_back(hota);
      s.hota += hota / kAlphas;
      s.deta += deta / kAlphas;
      s.assa += assa / kAlphas;
      s.loca += (tp[K] > 0 ? loc[K] / tp[K] : 1.0) / kAlphas;
    }
  }
  return s;
}

Fragmentation sweep_fragmentation(const std::vector<std::pair<std::string, std::uint32_t>>& observations) {
  std::map<std::string, std::set<std::uint32_t>> ids;
  for (const auto& [object, id] : observations) {
    if (!object.empty()) ids[object].insert(id);
  }
  Fragmentation f;
  for (const auto& entry : ids) {
    ++f.objects;
    if (entry.second.size() > 1) ++f.fragmented;
  }
  return f;
}

}  // namespace sgflow::tracker
