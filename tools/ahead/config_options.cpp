#include "tools/ahead/config_options.hpp"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "planning/learned_pra.hpp"

namespace ahead::cli {

void add_config_options(CLI::App* cmd, ConfigCliOptions& o) {
  cmd->add_option("--config", o.files,
                  "Configuration file (YAML; repeatable, later files win; see `ahead config --dump`)")
      ->take_all();
  cmd->add_option("--set", o.settings,
                  "Set one parameter, e.g. --set robot.max_speed_mps=0.3 (repeatable; wins over --config)")
      ->take_all();
}

void add_planner_options(CLI::App* cmd, ConfigCliOptions& o) {
  cmd->add_option("--backend", o.backend, "Planner backend: offline | openai | replay:FILE (planning.backend)");
  cmd->add_option("--record", o.record_path, "openai: also record every prompt and answer to this JSONL (replayable)");
  cmd->add_option("--llm-url", o.llm_url, "openai: base URL of an OpenAI-compatible server (planning.llm.base_url)");
  cmd->add_option("--brain-model", o.brain_model, "openai: model of the Brain (planning.llm.brain_model)");
  cmd->add_option("--cerebellum-model", o.cerebellum_model,
                  "openai: model of the Cerebellum (planning.llm.cerebellum_model)");
  cmd->add_option("--api-key-env", o.api_key_env,
                  "openai: environment variable holding the API key (planning.llm.api_key_env)");
  cmd->add_option(
      "--schema-placement", o.schema_placement,
      "openai: where the JSON schema goes: response_format (OpenAI), top_level (llama.cpp), guided_json (vLLM), "
      "json_object (Ollama), none (planning.llm.schema_placement)");
  cmd->add_option("--brain-images", o.brain_images,
                  "LLM Brain: send each option's view v_k as an image (on, the default) or not, for text-only models "
                  "(planning.llm.brain_images)")
      ->check(CLI::IsMember({"on", "off"}));
  add_pra_option(cmd, o);
  cmd->add_option("--brain-latency", o.brain_latency_s,
                  "Modelled Brain latency on the simulated clock, s (planning.latency.brain_s)");
  cmd->add_option("--cerebellum-latency", o.cerebellum_latency_s,
                  "Modelled Cerebellum latency on the simulated clock, s (planning.latency.cerebellum_s)");
}

void add_pra_option(CLI::App* cmd, ConfigCliOptions& o) {
  cmd->add_option("--pra", o.pra,
                  "Path-risk association: analytic, or learned (the paper's network; planning.pra.kind, weights in "
                  "planning.pra.weights)")
      ->check(CLI::IsMember({"analytic", "learned"}));
}

bool load_cli_parameters(const ConfigCliOptions& o, std::vector<firmware::ParamOverride> command_flags,
                         firmware::Parameters& out, std::string& error) {
  firmware::ConfigSources sources{.files = o.files, .overrides = {}, .settings = o.settings};
  const auto shorthand = [&](const char* flag, const char* name, const std::optional<std::string>& value) {
    if (value) sources.overrides.push_back({flag, name, *value});
  };
  shorthand("--backend", "planning.backend", o.backend);
  shorthand("--llm-url", "planning.llm.base_url", o.llm_url);
  shorthand("--brain-model", "planning.llm.brain_model", o.brain_model);
  shorthand("--cerebellum-model", "planning.llm.cerebellum_model", o.cerebellum_model);
  shorthand("--api-key-env", "planning.llm.api_key_env", o.api_key_env);
  shorthand("--schema-placement", "planning.llm.schema_placement", o.schema_placement);
  shorthand("--brain-latency", "planning.latency.brain_s", o.brain_latency_s);
  if (o.brain_images) {
    sources.overrides.push_back(
        {"--brain-images", "planning.llm.brain_images", *o.brain_images == "on" ? "true" : "false"});
  }
  shorthand("--cerebellum-latency", "planning.latency.cerebellum_s", o.cerebellum_latency_s);
  shorthand("--pra", "planning.pra.kind", o.pra);
  for (firmware::ParamOverride& f : command_flags) sources.overrides.push_back(std::move(f));
  firmware::Parameters p;
  if (!firmware::load_parameters(sources, p, error)) return false;
  const std::string& backend = p.backend;
  if (backend.rfind("replay:", 0) == 0 && !std::filesystem::exists(backend.substr(7))) {
    error = "planning.backend " + backend + ": " + backend.substr(7) + " does not exist";
    return false;
  }
  if (!o.record_path.empty() && backend != "openai") {
    error = "--record needs the openai backend (planning.backend is " + backend + ")";
    return false;
  }
  if (p.pra_selection.kind == planning::PraKind::kLearned) {
    std::string fallback;
    if (!planning::make_path_risk_associator(p.pra_selection, p.pra, error, fallback)) return false;
    if (!fallback.empty()) {
      spdlog::warn("{}; running the analytic PRA (planning.pra.on_weights_error: analytic)", fallback);
      p.pra_selection.kind = planning::PraKind::kAnalytic;
      p.pra_selection.fallback_reason = fallback;
    }
  }
  out = std::move(p);
  return true;
}

}  // namespace ahead::cli
