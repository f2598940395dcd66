// The PRA in the loop: a thin stage after the forecast that compiles the newest SOGM
// and path set into the risk set the planners read (S_k, R_k). Runs at the camera rate;
// a late result is dropped and the previous risk set kept.
#pragma once

#include <array>
#include <memory>

#include "perception/pipeline.hpp"
#include "planning/pra.hpp"
#include "planning/risk_compiler.hpp"
#include "rt/executive.hpp"

namespace ahead::planning {

class PraStage final : public rt::Stage {
 public:
  PraStage(const perception::Perception& perception, std::unique_ptr<PathRiskAssociator> pra,
           const AnalyticPraParams& bands = {}, const CompilerParams& compiler = {});
  void run(const rt::TickInfo& tick) noexcept override;
  void commit() noexcept override;
  void on_overrun(rt::OverrunPolicy policy) noexcept override;

  const RiskSet& risk() const { return *published_; }
  uint64_t compiled() const { return compiled_; }
  uint64_t overruns() const { return overruns_; }

 private:
  const perception::Perception& perception_;
  std::unique_ptr<PathRiskAssociator> pra_;
  AnalyticPraParams bands_;
  CompilerParams compiler_;
  std::array<PraHeads, kMaxPaths> scratch_{};
  std::unique_ptr<RiskSet> candidate_, published_;
  bool have_candidate_ = false;
  uint64_t compiled_ = 0, overruns_ = 0;
};

}  // namespace ahead::planning
