// Shared by the libFuzzer harnesses (tests/fuzz/README in the top README's "Reliability" section).
//
// A harness feeds one input to one parser and accepts only the outcome the parser documents for bad
// input (its error type, or an error value). Anything else escapes: an unexpected exception reaches
// libFuzzer as an abort, and ASan/UBSan report memory and undefined-behaviour errors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>

#include <unistd.h>

namespace sgflow::fuzz {

inline std::string text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// Writes `bytes` to this process's file /tmp/sgflow-fuzz-PID<suffix> (for parsers that read a path)
/// and returns its path.
inline std::string write_input(std::string_view bytes, const char* suffix) {
  const std::string path = "/tmp/sgflow-fuzz-" + std::to_string(::getpid()) + suffix;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) __builtin_trap();
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) __builtin_trap();
  std::fclose(f);
  return path;
}

/// The input split at its first line that is exactly `separator` (the second part empty when none).
inline std::pair<std::string, std::string> split_at(const std::string& input, std::string_view separator) {
  const std::string marker = "\n" + std::string(separator) + "\n";
  const std::size_t at = input.find(marker);
  if (at == std::string::npos) return {input, std::string()};
  return {input.substr(0, at + 1), input.substr(at + marker.size())};
}

}  // namespace sgflow::fuzz
