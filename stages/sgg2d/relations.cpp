#include "relations.hpp"

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/ml.hpp>

#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <csignal>
#include <filesystem>
#include <functional>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

namespace sgflow::sgg2d {

namespace {
constexpr const char* kFormat = "sgflow-sgg2d-rtrees";
constexpr int kVersion = 1;

// OpenCV 4.6's RTrees::read trusts the file: a split node without its two children, a class index past
// the labels or a missing `class_labels` give a forest whose predict() reads out of bounds (found by
// tests/fuzz/fuzz_sgg2d_model). So the model section is checked against what `sgflow train sgg2d` writes
// (kFeatures ordered inputs, a categorical response labelled by relation indices, trees in pre-order
// where a node with `splits` is followed by its two sub-trees) before OpenCV reads it. Throws a reason.
void check_forest_section(const cv::FileNode& m) {
  auto fail = [](const std::string& why) { throw std::runtime_error("the model section " + why); };
  auto integer = [&](const cv::FileNode& n, const char* name) {
    if (!n[name].isInt()) fail(std::string("has no integer '") + name + "'");
    return static_cast<int>(n[name]);
  };
  auto ints = [&](const cv::FileNode& n, const char* name, bool required) {
    std::vector<int> v;
    const cv::FileNode f = n[name];
    if (f.empty() && !required) return v;
    if (!f.isSeq()) fail(std::string("has no list '") + name + "'");
    for (const auto& e : f) {
      if (!e.isInt()) fail(std::string("'") + name + "' holds a non-integer");
      v.push_back(static_cast<int>(e));
    }
    return v;
  };
  if (!m.isMap()) fail("is missing");
  const int relations = static_cast<int>(kRelations.size());
  // OpenCV reads format 2 (and older) differently; a format-2 header over a format-3 forest made
  // predict() read address 0x8 (fuzz_sgg2d_model in CI).
  if (integer(m, "format") != 3) fail("is not OpenCV's format 3, which `sgflow train sgg2d` writes");
  if (integer(m, "is_classifier") != 1 || integer(m, "var_all") != kFeatures + 1 || integer(m, "var_count") != kFeatures ||
      integer(m, "ord_var_count") != kFeatures || integer(m, "cat_var_count") != 1) {
    fail("is not a classifier over " + std::to_string(kFeatures) + " ordered features");
  }
  const auto var_idx = ints(m, "var_idx", false);
  for (std::size_t k = 0; k < var_idx.size(); ++k) {
    if (var_idx.size() != static_cast<std::size_t>(kFeatures) || var_idx[k] != static_cast<int>(k)) fail("has an unexpected var_idx");
  }
  const auto var_type = ints(m, "var_type", true);
  if (var_type.size() != static_cast<std::size_t>(kFeatures + 1) || var_type.back() != 1 ||
      std::any_of(var_type.begin(), var_type.end() - 1, [](int t) { return t != 0; })) {
    fail("has an unexpected var_type");
  }
  const auto cat_ofs = ints(m, "cat_ofs", false);
  if (cat_ofs.size() % 2 != 0 || std::any_of(cat_ofs.begin(), cat_ofs.end(), [](int v) { return v != 0; })) fail("has categorical inputs");
  if (!m["cat_map"].empty()) fail("has categorical inputs");
  // The relations the training data had (a small training set may lack some): ascending relation indices.
  const auto labels = ints(m, "class_labels", true);
  if (labels.empty()) fail("has no class_labels");
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (labels[k] < 0 || labels[k] >= relations || (k > 0 && labels[k] <= labels[k - 1])) fail("has class labels that are not relation indices");
  }
  const int classes = static_cast<int>(labels.size());
  if (const cv::FileNode ms = m["missing_subst"]; !ms.empty() && (!ms.isSeq() || ms.size() != static_cast<std::size_t>(kFeatures + 1))) {
    fail("has a missing_subst of the wrong size");
  }
  const cv::FileNode trees = m["trees"];
  if (!trees.isSeq() || trees.size() == 0 || integer(m, "ntrees") != static_cast<int>(trees.size())) fail("has no trees, or not ntrees of them");
  for (const auto& tree : trees) {
    const cv::FileNode nodes = tree["nodes"];
    if (!nodes.isSeq() || nodes.size() == 0) fail("has a tree without nodes");
    int open = 1;  // sub-trees still to come: one (the root), then one more per split node
    for (const auto& node : nodes) {
      if (open == 0) fail("has a tree with nodes after its last leaf");
      --open;
      if (!node.isMap() || (!node["value"].isReal() && !node["value"].isInt())) fail("has a node without a value");
      const int cls = integer(node, "norm_class_idx");
      if (cls < 0 || cls >= classes) fail("has a node of class " + std::to_string(cls) + " of " + std::to_string(classes));
      const cv::FileNode splits = node["splits"];
      if (splits.empty()) continue;
      if (!splits.isSeq() || splits.size() == 0) fail("has a node with malformed splits");
      for (const auto& sp : splits) {
        if (!sp.isMap()) fail("has a malformed split");
        const int var = integer(sp, "var");
        if (var < 0 || var >= kFeatures || !(sp["le"].isReal() || sp["le"].isInt()) || !sp["in"].empty() || !sp["not_in"].empty()) {
          fail("has a split that is not a threshold on one of the features");
        }
      }
      open += 2;
    }
    if (open != 0) fail("has a tree whose split nodes lack children");
  }
}
}  // namespace

int relation_index(const std::string& name) {
  for (std::size_t k = 0; k < kRelations.size(); ++k) {
    if (name == kRelations[k]) return static_cast<int>(k);
  }
  return -1;
}

std::string track_name(const msg::Track& t) { return t.class_name + "#" + std::to_string(t.id); }

const std::array<const char*, kFeatures>& feature_names() {
  static const std::array<const char*, kFeatures> names{
      "box_dx",        "box_dy",        "box_log_w_ratio", "box_log_h_ratio", "box_iou",        "box_inter_over_a", "box_inter_over_b",
      "box_a_bottom_minus_b_top", "depth_diff", "depth_log_ratio", "centroid_dx", "centroid_dy", "centroid_dz", "a_bottom_minus_b_top",
      "a_top_minus_b_bottom", "a_bottom_minus_b_bottom", "a_top_minus_b_top", "overlap_x", "overlap_y", "footprint_gap",
      "a_centre_outside_b", "b_centre_outside_a", "a_height", "b_height", "a_width", "b_width"};
  return names;
}

std::array<float, kFeatures> pair_features(const msg::Track& a, const msg::Track& b) {
  std::array<float, kFeatures> f{};
  const auto& A = a.box;
  const auto& B = b.box;
  const double n = std::max(1.0, 0.5 * (std::sqrt(std::max(1.0, A.width * A.height)) + std::sqrt(std::max(1.0, B.width * B.height))));
  const double ix = std::max(0.0, std::min(A.x + A.width, B.x + B.width) - std::max(A.x, B.x));
  const double iy = std::max(0.0, std::min(A.y + A.height, B.y + B.height) - std::max(A.y, B.y));
  const double inter = ix * iy, area_a = std::max(1.0, A.width * A.height), area_b = std::max(1.0, B.width * B.height);
  f[0] = static_cast<float>(((B.x + B.width / 2) - (A.x + A.width / 2)) / n);
  f[1] = static_cast<float>(((B.y + B.height / 2) - (A.y + A.height / 2)) / n);
  f[2] = static_cast<float>(std::log(std::max(1.0, A.width) / std::max(1.0, B.width)));
  f[3] = static_cast<float>(std::log(std::max(1.0, A.height) / std::max(1.0, B.height)));
  f[4] = static_cast<float>(inter / (area_a + area_b - inter));
  f[5] = static_cast<float>(inter / area_a);
  f[6] = static_cast<float>(inter / area_b);
  f[7] = static_cast<float>(((A.y + A.height) - B.y) / n);
  const double da = a.depth > 0 ? a.depth : 1.0, db = b.depth > 0 ? b.depth : 1.0;
  f[8] = static_cast<float>(da - db);
  f[9] = static_cast<float>(std::log(da / db));
  const auto& pa = a.position_now;
  const auto& pb = b.position_now;
  f[10] = static_cast<float>(pa.x - pb.x);
  f[11] = static_cast<float>(pa.y - pb.y);
  f[12] = static_cast<float>(pa.z - pb.z);
  const auto &alo = a.extent_min, &ahi = a.extent_max, &blo = b.extent_min, &bhi = b.extent_max;
  f[13] = static_cast<float>(alo.z - bhi.z);
  f[14] = static_cast<float>(ahi.z - blo.z);
  f[15] = static_cast<float>(alo.z - blo.z);
  f[16] = static_cast<float>(ahi.z - bhi.z);
  const double ox = std::min(ahi.x, bhi.x) - std::max(alo.x, blo.x), oy = std::min(ahi.y, bhi.y) - std::max(alo.y, blo.y);
  f[17] = static_cast<float>(ox);
  f[18] = static_cast<float>(oy);
  f[19] = static_cast<float>(std::hypot(std::max(0.0, -ox), std::max(0.0, -oy)));
  auto outside = [](const msg::Vector3& p, const msg::Vector3& lo, const msg::Vector3& hi) {
    return std::max(std::abs(p.x - 0.5 * (lo.x + hi.x)) - 0.5 * (hi.x - lo.x), std::abs(p.y - 0.5 * (lo.y + hi.y)) - 0.5 * (hi.y - lo.y));
  };
  f[20] = static_cast<float>(outside(pa, blo, bhi));
  f[21] = static_cast<float>(outside(pb, alo, ahi));
  f[22] = static_cast<float>(ahi.z - alo.z);
  f[23] = static_cast<float>(bhi.z - blo.z);
  f[24] = static_cast<float>(std::max(ahi.x - alo.x, ahi.y - alo.y));
  f[25] = static_cast<float>(std::max(bhi.x - blo.x, bhi.y - blo.y));
  return f;
}

PairClassifier::~PairClassifier() = default;

std::vector<PairClassifier::Verdict> GeometricClassifier::classify(const std::vector<std::array<float, kFeatures>>& pairs) {
  std::vector<Verdict> out;
  out.reserve(pairs.size());
  for (const auto& f : pairs) {
    const double a_bottom_b_top = f[13], b_bottom_a_top = -f[14], a_bottom_b_bottom = f[15];
    const bool footprints_overlap = f[17] > 0 && f[18] > 0;
    int r = 0;
    if (f[20] < 0 && a_bottom_b_top < -o_.contact && a_bottom_b_bottom > -0.01) r = relation_index("in");
    else if (std::abs(a_bottom_b_top) <= o_.contact && f[20] < 0.01) r = relation_index("on");
    else if (b_bottom_a_top >= -o_.contact && b_bottom_a_top <= 0.30 && footprints_overlap) r = relation_index("under");
    else if (f[19] <= o_.next_to && f[14] > 0 && -f[13] > 0) r = relation_index("next_to");
    out.push_back({r, 1.0});
  }
  return out;
}

// ---- random trees ------------------------------------------------------------------------------------

struct ForestClassifier::Impl {
  cv::Ptr<cv::ml::RTrees> forest;
  int trees = 0;
};

ForestClassifier::ForestClassifier() : impl_(std::make_unique<Impl>()) {}
ForestClassifier::~ForestClassifier() = default;

std::unique_ptr<ForestClassifier> ForestClassifier::train(const std::vector<std::array<float, kFeatures>>& x, const std::vector<int>& y,
                                                          const TrainOptions& o) {
  if (x.empty() || x.size() != y.size()) throw std::invalid_argument("sgg2d training needs as many labels as feature rows, and at least one");
  cv::Mat samples(static_cast<int>(x.size()), kFeatures, CV_32F), labels(static_cast<int>(y.size()), 1, CV_32S);
  std::vector<double> counts(kRelations.size(), 0.0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::copy(x[i].begin(), x[i].end(), samples.ptr<float>(static_cast<int>(i)));
    labels.at<int>(static_cast<int>(i)) = y[i];
    counts[static_cast<std::size_t>(y[i])] += 1;
  }
  auto model = std::unique_ptr<ForestClassifier>(new ForestClassifier());
  cv::Ptr<cv::ml::RTrees> f = cv::ml::RTrees::create();
  f->setMaxDepth(o.max_depth);
  f->setMinSampleCount(o.min_samples);
  f->setCalculateVarImportance(false);
  f->setActiveVarCount(0);  // sqrt(features)
  f->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER, o.trees, 0));
  if (o.balance) {
    // One weight per class present in the labels, in label order (OpenCV's requirement).
    std::vector<double> w;
    for (std::size_t k = 0; k < kRelations.size(); ++k) {
      if (counts[k] > 0) w.push_back(static_cast<double>(x.size()) / counts[k]);
    }
    f->setPriors(cv::Mat(w, true).reshape(1, 1));
  }
  f->train(cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, labels));
  model->impl_->forest = f;
  model->impl_->trees = o.trees;
  return model;
}

void ForestClassifier::save(const std::string& path, const std::string& provenance) const {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw std::runtime_error(path + ": cannot write the model");
  fs << "sgflow_format" << kFormat << "version" << kVersion << "features" << kFeatures << "trees" << impl_->trees;
  fs << "relations" << "[";
  for (const char* r : kRelations) fs << r;
  fs << "]";
  fs << "provenance" << provenance;
  fs << "model" << "{";
  impl_->forest->write(fs);
  fs << "}";
}

namespace {

// The model file's text, gunzipped when it is gzip-compressed (zlib reads a plain file as it is). A NUL
// byte is refused before OpenCV sees the text: OpenCV 4.6's YAML parser loops forever on one
// (fuzz_sgg2d_model in CI), and no model `sgflow train sgg2d` writes has one.
std::string model_text(const std::string& path) {
  constexpr std::size_t kLimit = 256u << 20;  // 27 times the shipped model's 9.5 MB
  gzFile f = gzopen(path.c_str(), "rb");
  if (f == nullptr) throw std::runtime_error(path + ": cannot open the sgg2d model file");
  std::string text;
  std::array<char, 1 << 16> buffer;
  int n = 0;
  while ((n = gzread(f, buffer.data(), static_cast<unsigned>(buffer.size()))) > 0) {
    text.append(buffer.data(), static_cast<std::size_t>(n));
    if (text.size() > kLimit) {
      gzclose(f);
      throw std::runtime_error(path + ": the sgg2d model is over " + std::to_string(kLimit >> 20) + " MiB uncompressed");
    }
  }
  int code = Z_OK;
  const std::string why = n < 0 ? gzerror(f, &code) : "";
  const int closed = gzclose(f);
  if (n < 0) throw std::runtime_error(path + ": the sgg2d model cannot be decompressed (" + why + ")");
  if (closed != Z_OK) throw std::runtime_error(path + ": the sgg2d model's compressed stream is truncated or corrupt");
  if (const auto at = text.find('\0'); at != std::string::npos) {
    throw std::runtime_error(path + ": not an OpenCV model file (a NUL byte at offset " + std::to_string(at) + " of its text)");
  }
  return text;
}

// OpenCV 4.6's YAML parser never returns on some malformed text: fuzz_sgg2d_model found a NUL byte
// (refused above) and a document marker run into the next key. Which inputs do it is not known, so the
// text is first parsed in a child process, and only then in this one. The child may use 3 s of CPU plus
// 1 s per MB of text (RLIMIT_CPU: a parser that loops is killed by SIGXCPU, however loaded the machine)
// and dies with its parent. A text already parsed this way in this process (the same bytes: an
// evaluation opens the model once per episode) is not checked again. Where no verdict comes (fork()
// fails, or after 60 s plus 3 ms per kB of wall time the child has neither finished nor used its CPU:
// starved, or stuck on a lock another thread held at the fork), the parse runs here directly.
void check_parser_finishes(const std::string& path, const std::string& text) {
  static std::mutex mutex;
  static std::set<std::pair<std::size_t, std::size_t>> finished;  // (size, hash) of texts that parsed
  const std::pair<std::size_t, std::size_t> key{text.size(), std::hash<std::string>{}(text)};
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (finished.count(key) != 0) return;
  }
  const rlim_t cpu_seconds = 3 + static_cast<rlim_t>(text.size() >> 20);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return;
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(0);
    const rlimit limit{cpu_seconds, cpu_seconds + 1};
    setrlimit(RLIMIT_CPU, &limit);
    try {
      cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    } catch (...) {
    }
    _exit(0);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(60000 + 3 * (text.size() / 1000));
  int status = 0;
  pid_t done = 0;
  while (true) {
    done = waitpid(pid, &status, WNOHANG);
    if (done == -1 && errno == EINTR) continue;
    if (done != 0 || std::chrono::steady_clock::now() >= deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (done == 0) {  // no verdict: see above
    kill(pid, SIGKILL);
    while (waitpid(pid, &status, 0) == -1 && errno == EINTR) {
    }
    return;
  }
  if (done != pid) return;  // waitpid failed (SIGCHLD ignored: ECHILD): no verdict
  if (WIFSIGNALED(status) && WTERMSIG(status) == SIGXCPU) {
    throw std::runtime_error(path + ": not an OpenCV model file (OpenCV's parser did not finish reading it in " + std::to_string(cpu_seconds) +
                             " s of CPU)");
  }
  if (WIFSIGNALED(status)) {
    throw std::runtime_error(path + ": not an OpenCV model file (OpenCV's parser crashed on it, signal " + std::to_string(WTERMSIG(status)) + ")");
  }
  const std::lock_guard<std::mutex> lock(mutex);
  finished.insert(key);
}

}  // namespace

std::unique_ptr<ForestClassifier> ForestClassifier::load(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error(path + ": sgg2d model file not found");
  const std::string text = model_text(path);
  check_parser_finishes(path, text);
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": not an OpenCV model file (" + e.msg + ")");
  } catch (const std::exception& e) {  // OpenCV's parser lets std::length_error through on some garbage
    throw std::runtime_error(path + ": not an OpenCV model file (" + e.what() + ")");
  }
  if (!fs.isOpened()) throw std::runtime_error(path + ": not an OpenCV model file");
  // OpenCV's accessors throw cv::Exception on a file of the wrong shape (a top-level list: `isMap()`),
  // and a header field of the wrong type reads as 0 or "": both end in the errors below.
  auto model = std::unique_ptr<ForestClassifier>(new ForestClassifier());
  try {
    if (!fs.root().isMap()) throw std::runtime_error(path + ": not an sgg2d random-trees model (the file is not a mapping)");
    const cv::FileNode format_node = fs["sgflow_format"];
    const std::string format = format_node.isString() ? static_cast<std::string>(format_node) : "";
    if (format != kFormat) throw std::runtime_error(path + ": not an sgg2d random-trees model (format '" + format + "', expected '" + kFormat + "')");
    const int version = fs["version"].isInt() ? static_cast<int>(fs["version"]) : -1;
    const int features = fs["features"].isInt() ? static_cast<int>(fs["features"]) : -1;
    if (version != kVersion) {
      throw std::runtime_error(path + ": sgg2d model version " + std::to_string(version) + ", this build reads version " + std::to_string(kVersion) +
                               "; retrain with `sgflow train sgg2d`");
    }
    if (features != kFeatures) {
      throw std::runtime_error(path + ": the model uses " + std::to_string(features) + " features, this build computes " + std::to_string(kFeatures));
    }
    try {
      check_forest_section(fs["model"]);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(path + ": " + e.what());
    }
    model->impl_->forest = cv::ml::RTrees::create();
    try {
      model->impl_->forest->read(fs["model"]);
    } catch (const cv::Exception& e) {
      throw std::runtime_error(path + ": the model section cannot be read (" + e.msg + ")");
    }
    model->impl_->trees = fs["trees"].isInt() ? static_cast<int>(fs["trees"]) : 0;
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": not an sgg2d random-trees model (" + e.msg + ")");
  }
  if (!model->impl_->forest->isTrained()) throw std::runtime_error(path + ": the model section holds no trained forest");
  return model;
}

std::vector<PairClassifier::Verdict> ForestClassifier::classify(const std::vector<std::array<float, kFeatures>>& pairs) {
  std::vector<Verdict> out;
  if (pairs.empty()) return out;
  cv::Mat samples(static_cast<int>(pairs.size()), kFeatures, CV_32F);
  for (std::size_t i = 0; i < pairs.size(); ++i) std::copy(pairs[i].begin(), pairs[i].end(), samples.ptr<float>(static_cast<int>(i)));
  cv::Mat votes;
  impl_->forest->getVotes(samples, votes, 0);
  // Row 0 holds the class labels; row i + 1 the votes of sample i.
  for (int i = 0; i < samples.rows; ++i) {
    int best = 0, total = 0;
    for (int c = 0; c < votes.cols; ++c) {
      total += votes.at<int>(i + 1, c);
      if (votes.at<int>(i + 1, c) > votes.at<int>(i + 1, best)) best = c;
    }
    out.push_back({votes.at<int>(0, best), total > 0 ? static_cast<double>(votes.at<int>(i + 1, best)) / total : 0.0});
  }
  return out;
}

// ---- ONNX ----------------------------------------------------------------------------------------------

struct OnnxClassifier::Impl {
  cv::dnn::Net net;
  std::string path;
};

OnnxClassifier::OnnxClassifier(const std::string& path) : impl_(std::make_unique<Impl>()) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error(path + ": ONNX relation model not found");
  impl_->path = path;
  try {
    impl_->net = cv::dnn::readNetFromONNX(path);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": OpenCV DNN cannot load it: " + e.msg);
  }
  // Check the contract on one blank pair.
  const auto v = classify({std::array<float, kFeatures>{}});
  (void)v;
}

OnnxClassifier::~OnnxClassifier() = default;

std::vector<PairClassifier::Verdict> OnnxClassifier::classify(const std::vector<std::array<float, kFeatures>>& pairs) {
  std::vector<Verdict> out;
  if (pairs.empty()) return out;
  cv::Mat samples(static_cast<int>(pairs.size()), kFeatures, CV_32F);
  for (std::size_t i = 0; i < pairs.size(); ++i) std::copy(pairs[i].begin(), pairs[i].end(), samples.ptr<float>(static_cast<int>(i)));
  cv::Mat scores;
  try {
    impl_->net.setInput(samples);
    scores = impl_->net.forward();
  } catch (const cv::Exception& e) {
    throw std::runtime_error(impl_->path + ": inference on [" + std::to_string(pairs.size()) + ", " + std::to_string(kFeatures) + "] fails: " + e.msg);
  }
  scores = scores.reshape(1, static_cast<int>(pairs.size()));
  if (scores.cols != static_cast<int>(kRelations.size())) {
    throw std::runtime_error(impl_->path + ": the model outputs " + std::to_string(scores.cols) + " scores per pair, expected " +
                             std::to_string(kRelations.size()) + " (none, on, next_to, in, under)");
  }
  for (int i = 0; i < scores.rows; ++i) {
    const float* s = scores.ptr<float>(i);
    const int best = static_cast<int>(std::max_element(s, s + scores.cols) - s);
    double z = 0;
    for (int c = 0; c < scores.cols; ++c) z += std::exp(static_cast<double>(s[c] - s[best]));
    out.push_back({best, 1.0 / z});
  }
  return out;
}

msg::LocalSceneGraph local_graph(const msg::Tracks& tracks, PairClassifier& classifier, double min_confidence, const InteriorCheck* interiors) {
  msg::LocalSceneGraph g;
  g.stamp_ns = tracks.stamp_ns;
  g.view = tracks.view;
  std::vector<const msg::Track*> visible;
  for (const auto& t : tracks.tracks) {
    if (t.visible) {
      visible.push_back(&t);
      g.track_ids.push_back(t.id);
    }
  }
  std::vector<std::array<float, kFeatures>> x;
  std::vector<std::pair<const msg::Track*, const msg::Track*>> who;
  for (const auto* a : visible) {
    for (const auto* b : visible) {
      if (a == b) continue;
      x.push_back(pair_features(*a, *b));
      who.emplace_back(a, b);
    }
  }
  const auto verdicts = classifier.classify(x);
  for (std::size_t k = 0; k < verdicts.size(); ++k) {
    const auto& v = verdicts[k];
    if (v.relation <= 0 || v.relation >= static_cast<int>(kRelations.size()) || v.confidence < min_confidence) continue;
    const int r = interiors != nullptr ? interiors->relation(v.relation, *who[k].first, *who[k].second) : v.relation;
    g.triplets.push_back({track_name(*who[k].first), kRelations[static_cast<std::size_t>(r)], track_name(*who[k].second), v.confidence});
  }
  return g;
}

}  // namespace sgflow::sgg2d
