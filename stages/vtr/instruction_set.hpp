// Grounding evaluation sets (examples/vtr/instructions.yaml): categories of instructions, each with the
// targets it means on the map (or a refusal). Read and checked whole before any map is built, so a bad
// file is refused at once with FILE:LINE:COL.
#pragma once

#include <string>
#include <vector>

namespace sgflow::vtr {

struct GroundTarget {
  enum class Kind { kPlant, kLine, kRow, kPlants };
  Kind kind = Kind::kPlant;
  int number = 0;     // the line (plant, plants, line) or the row (row)
  std::string plant;  // kPlant: a plant index, or first / middle / last; kPlants: the first of the range
  std::string to;     // kPlants: the last of the range (an index, or first / middle / last)
  int step = 1;       // kPlants: every step-th plant from `plant`
  std::vector<std::string> except;  // kPlants: plants left out (indices, or first / middle / last)
};

enum class Split { kDev, kTest };
/// The fixed split rule: an item's 0-based position in its category, even -> dev, odd -> test.
inline Split split_of(std::size_t position_in_category) { return position_in_category % 2 == 0 ? Split::kDev : Split::kTest; }
inline const char* split_name(Split s) { return s == Split::kDev ? "dev" : "test"; }

struct GroundItem {
  std::string text;
  bool expect_refusal = false;
  std::vector<GroundTarget> targets;
  std::string where;  // FILE:LINE, for messages about this item
  Split split = Split::kDev;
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
