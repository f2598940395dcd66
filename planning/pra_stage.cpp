#include "planning/pra_stage.hpp"

#include <utility>

namespace ahead::planning {

PraStage::PraStage(const perception::ScanOutput& scan, const perception::PathSet& paths,
                   const perception::SogmOutput& sogm, RiskOutput& out, std::unique_ptr<PathRiskAssociator> pra,
                   const AnalyticPraParams& bands, const CompilerParams& compiler)
    : scan_(scan), paths_(paths), sogm_(sogm), out_(out), pra_(std::move(pra)), bands_(bands), compiler_(compiler) {}

void PraStage::run(const rt::TickInfo&) noexcept {
  have_candidate_ = scan_.fresh;
  if (!have_candidate_) return;  // nothing new: keep the published set (its stamp tells its age)
  associate_and_compile(*pra_, sogm_.newest(), paths_, bands_, compiler_, scratch_, out_.back());
}

void PraStage::commit() noexcept {
  if (!have_candidate_) return;
  out_.publish();
  ++compiled_;
}

void PraStage::on_overrun(rt::OverrunPolicy) noexcept {
  have_candidate_ = false;
  ++overruns_;
}

}  // namespace ahead::planning
