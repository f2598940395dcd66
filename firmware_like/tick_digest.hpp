// Digests of a tick's outputs for replay checks: 64-bit hashes over every field's bits
// (never over raw struct bytes: padding is not part of a value), so two runs' outputs
// agree exactly when every field is bit-identical (a collision aside).
#pragma once

#include <cstdint>

#include "perception/sogm.hpp"
#include "perception/types.hpp"
#include "planning/risk_schema.hpp"

namespace ahead::firmware {

uint64_t digest(const perception::PathSet& paths) noexcept;
uint64_t digest(const perception::TrackSet& tracks) noexcept;
uint64_t digest(const perception::Sogm& sogm) noexcept;
uint64_t digest(const planning::RiskSet& risk) noexcept;

}  // namespace ahead::firmware
