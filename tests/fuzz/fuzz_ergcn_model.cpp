// The E-RGCN model file (ergcn::Model::load, what the ergcn stage's `model` parameter and `sgflow eval
// ergcn --model` read): bad input throws std::runtime_error naming the file. An accepted model must run:
// it embeds a two-node graph and scores its pair to a probability in [0, 1].
#include "fuzz_support.hpp"

#include "ergcn.hpp"

#include <cmath>
#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = sgflow::fuzz::write_input(sgflow::fuzz::text(data, size), ".model");
  try {
    const auto model = sgflow::ergcn::Model::load(path);
    sgflow::ergcn::Graph g;
    g.source = "fuzz";
    for (int i = 0; i < 2; ++i) {
      sgflow::ergcn::Node n;
      n.id = i + 1;
      n.class_name = model.classes().empty() ? "thing" : model.classes().front();
      n.t_start = i;
      n.t_end = i + 1;
      n.position = {0.1 * i, 0.0, 0.0};
      g.nodes.push_back(n);
    }
    g.pairs.push_back({1, 2, 0});
    const auto prepared = sgflow::ergcn::prepare(g, model.classes(), model.config().subgraphs);
    const auto e = model.embed(prepared);
    const double p = model.probability(e, 0, 1, &prepared);
    if (!(p >= 0 && p <= 1)) __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  return 0;
}
