#include "planning/pra_stage.hpp"

#include <utility>

namespace ahead::planning {

PraStage::PraStage(const perception::Perception& perception, std::unique_ptr<PathRiskAssociator> pra,
                   const AnalyticPraParams& bands, const CompilerParams& compiler)
    : perception_(perception),
      pra_(std::move(pra)),
      bands_(bands),
      compiler_(compiler),
      candidate_(std::make_unique<RiskSet>()),
      published_(std::make_unique<RiskSet>()) {}

void PraStage::run(const rt::TickInfo&) noexcept {
  have_candidate_ = perception_.fresh_this_tick();
  if (!have_candidate_) return;  // nothing new: keep the published set (its stamp tells its age)
  associate_and_compile(*pra_, perception_.sogm(), perception_.paths(), bands_, compiler_, scratch_, *candidate_);
}

void PraStage::commit() noexcept {
  if (!have_candidate_) return;
  std::swap(candidate_, published_);
  ++compiled_;
}

void PraStage::on_overrun(rt::OverrunPolicy) noexcept {
  have_candidate_ = false;
  ++overruns_;
}

}  // namespace ahead::planning
