// The PRA in the loop: a thin stage after the forecast that compiles the newest SOGM
// and path set into the risk set the planners read (S_k, R_k). Runs at the camera rate;
// a late result is dropped and the previous risk set kept.
#pragma once

#include <array>
#include <memory>

#include "perception/handoff.hpp"
#include "planning/pra.hpp"
#include "planning/risk_compiler.hpp"
#include "rt/double_buffer.hpp"
#include "rt/executive.hpp"

namespace ahead::planning {

// pra -> agents: the newest risk set, swapped in without a copy.
using RiskOutput = rt::DoubleBuffer<RiskSet>;

class PraStage final : public rt::Stage {
 public:
  // Reads the scan (is there a fresh one), the paths and the SOGM; writes out.
  PraStage(const perception::ScanOutput& scan, const perception::PathSet& paths, const perception::SogmOutput& sogm,
           RiskOutput& out, std::unique_ptr<PathRiskAssociator> pra, const AnalyticPraParams& bands = {},
           const CompilerParams& compiler = {});
  void run(const rt::TickInfo& tick) noexcept override;
  void commit() noexcept override;
  void on_overrun(rt::OverrunPolicy policy) noexcept override;

  uint64_t compiled() const { return compiled_; }
  uint64_t overruns() const { return overruns_; }
  const PathRiskAssociator& pra() const { return *pra_; }

 private:
  const perception::ScanOutput& scan_;
  const perception::PathSet& paths_;
  const perception::SogmOutput& sogm_;
  RiskOutput& out_;
  std::unique_ptr<PathRiskAssociator> pra_;
  AnalyticPraParams bands_;
  CompilerParams compiler_;
  std::array<PraHeads, kMaxPaths> scratch_{};
  bool have_candidate_ = false;
  uint64_t compiled_ = 0, overruns_ = 0;
};

}  // namespace ahead::planning
