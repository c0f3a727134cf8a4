// Grounding evaluation sets (examples/vtr/instructions.yaml): categories of instructions, each with the
// targets it means on the map (or a refusal). Read and checked whole before any map is built, so a bad
// file is refused at once with FILE:LINE:COL.
#pragma once

#include <string>
#include <vector>

namespace sgflow::vtr {

struct GroundTarget {
  enum class Kind { kPlant, kLine, kRow };
  Kind kind = Kind::kPlant;
  int number = 0;     // the line (plant, line) or the row (row)
  std::string plant;  // kPlant: a plant index, or first / middle / last
};

struct GroundItem {
  std::string text;
  bool expect_refusal = false;
  std::vector<GroundTarget> targets;
  std::string where;  // FILE:LINE, for messages about this item
};

struct GroundCategory {
  std::string name;
  std::vector<GroundItem> items;
};

/// Parses a set; throws std::invalid_argument naming FILE:LINE:COL for any problem (never a yaml-cpp
/// exception).
std::vector<GroundCategory> parse_instruction_set(const std::string& yaml, const std::string& file);
std::vector<GroundCategory> load_instruction_set(const std::string& path);

}  // namespace sgflow::vtr
