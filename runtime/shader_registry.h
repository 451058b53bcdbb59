// SPIR-V of every shaders/*.comp, compiled and embedded at build time.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

namespace dytanvo::shaders {
// The words of shaders/<name>.comp, or an empty span if no such shader was built.
std::span<const uint32_t> find(std::string_view name);
}  // namespace dytanvo::shaders
