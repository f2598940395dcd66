#include "tools/ahead/planner_options.hpp"

#include <filesystem>

namespace ahead::cli {

void add_planner_options(CLI::App* cmd, PlannerCliOptions& o) {
  cmd->add_option("--backend", o.backend, "Planner backend: offline | openai | replay:FILE")->capture_default_str();
  cmd->add_option("--record", o.record_path, "openai: also record every prompt and answer to this JSONL (replayable)");
  cmd->add_option("--llm-url", o.llm_url, "openai: base URL of an OpenAI-compatible server")->capture_default_str();
  cmd->add_option("--brain-model", o.brain_model, "openai: model of the Brain")->capture_default_str();
  cmd->add_option("--cerebellum-model", o.cerebellum_model, "openai: model of the Cerebellum")->capture_default_str();
  cmd->add_option("--api-key-env", o.api_key_env, "openai: environment variable holding the API key")->capture_default_str();
  cmd->add_option("--schema-placement", o.schema_placement,
                  "openai: where the JSON schema goes: response_format (OpenAI), top_level (llama.cpp), guided_json (vLLM), "
                  "json_object (Ollama), none")
      ->capture_default_str()
      ->check(CLI::IsMember({"response_format", "top_level", "guided_json", "json_object", "none"}));
  cmd->add_option("--brain-latency", o.brain_latency_s, "Modelled Brain latency on the simulated clock (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 30.0));
  cmd->add_option("--cerebellum-latency", o.cerebellum_latency_s, "Modelled Cerebellum latency on the simulated clock (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 30.0));
}

bool apply_planner_options(const PlannerCliOptions& o, firmware::EpisodeOptions& out, std::string& error) {
  if (o.backend != "offline" && o.backend != "openai" && o.backend.rfind("replay:", 0) != 0) {
    error = "--backend '" + o.backend + "': expected offline, openai or replay:FILE";
    return false;
  }
  if (o.backend.rfind("replay:", 0) == 0 && !std::filesystem::exists(o.backend.substr(7))) {
    error = "--backend " + o.backend + ": " + o.backend.substr(7) + " does not exist";
    return false;
  }
  if (!o.record_path.empty() && o.backend != "openai") {
    error = "--record needs --backend openai";
    return false;
  }
  out.backend = o.backend;
  out.record_path = o.record_path;
  out.openai.base_url = o.llm_url;
  out.openai.brain_model = o.brain_model;
  out.openai.cerebellum_model = o.cerebellum_model;
  out.openai.api_key_env = o.api_key_env;
  using P = planning::SchemaPlacement;
  out.openai.schema_placement = o.schema_placement == "top_level"     ? P::kTopLevel
                                : o.schema_placement == "guided_json" ? P::kGuidedJson
                                : o.schema_placement == "json_object" ? P::kJsonObject
                                : o.schema_placement == "none"        ? P::kNone
                                                                      : P::kResponseFormat;
  out.planner_timing.brain_latency_ns = static_cast<int64_t>(o.brain_latency_s * 1e9);
  out.planner_timing.cerebellum_latency_ns = static_cast<int64_t>(o.cerebellum_latency_s * 1e9);
  return true;
}

}  // namespace ahead::cli
