#include "firmware_like/dds/dds_bridge.hpp"

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include <dds/dds.h>
#include <dds/ddsrt/log.h>
#include <spdlog/spdlog.h>

#include "ahead_msgs.h"
#include "planning/action_script.hpp"
#include "rt/fixed_string.hpp"
#include "rt/time.hpp"

#ifndef AHEAD_DDS_SECURITY_DIR
#error "AHEAD_DDS_SECURITY_DIR: the folder of CycloneDDS's security plugins (firmware_like/CMakeLists.txt)"
#endif

namespace ahead::firmware::dds {
namespace {

// Cut at a character boundary: a split UTF-8 sequence would make the text invalid for
// every reader (nlohmann's dump throws on it).
template <size_t N>
void copy_text(char (&out)[N], std::string_view text) {
  const std::string_view cut = rt::utf8_prefix(text, N - 1);
  if (!cut.empty()) std::memcpy(out, cut.data(), cut.size());  // an empty view's data() may be null
  out[cut.size()] = '\0';
}

std::string dds_error(const std::string& what, dds_return_t rc) { return what + ": " + dds_strretcode(rc); }

// CycloneDDS's own error and warning lines while a participant is created (its reason
// for refusing a certificate or document goes there, not into the return code).
class CycloneLog {
 public:
  // The sink is set and reset outside our mutex: CycloneDDS calls sink() holding its own
  // log lock, so taking ours around dds_set_log_sink would invert the lock order.
  CycloneLog() {
    {
      std::lock_guard lock(mutex());
      active() = this;
    }
    dds_set_log_mask(DDS_LC_ERROR | DDS_LC_WARNING | DDS_LC_FATAL);
    dds_set_log_sink(&CycloneLog::sink, nullptr);
  }
  ~CycloneLog() {
    dds_set_log_sink(nullptr, nullptr);  // CycloneDDS's default sink again
    std::lock_guard lock(mutex());
    if (active() == this) active() = nullptr;
  }
  CycloneLog(const CycloneLog&) = delete;
  CycloneLog& operator=(const CycloneLog&) = delete;
  std::string text() const {
    std::lock_guard lock(mutex());
    return lines_;
  }

 private:
  static void sink(void*, const dds_log_data_t* data) {
    std::lock_guard lock(mutex());
    if (active() == nullptr || active()->lines_.size() > 2000) return;
    std::string line(data->message, data->size);
    while (!line.empty() && (line.back() == '\n' || line.back() == ' ')) line.pop_back();
    if (line.empty()) return;
    if (!active()->lines_.empty()) active()->lines_ += "; ";
    active()->lines_ += line;
  }
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static CycloneLog*& active() {
    static CycloneLog* a = nullptr;
    return a;
  }
  std::string lines_;
};

std::string file_uri(const std::string& path) { return "file:" + std::filesystem::absolute(path).string(); }

struct SecurityPaths {
  std::string identity_ca, permissions_ca, governance, certificate, private_key, permissions;
};
SecurityPaths security_paths(const SecurityFiles& f) {
  const std::filesystem::path dir(f.dir), id = dir / f.identity;
  return {(dir / "identity_ca.pem").string(), (dir / "permissions_ca.pem").string(),
          (dir / "governance.p7s").string(),  (id / "cert.pem").string(),
          (id / "key.pem").string(),          (id / "permissions.p7s").string()};
}

void set_security_qos(dds_qos_t* qos, const SecurityFiles& files) {
  const SecurityPaths p = security_paths(files);
  const std::string lib = AHEAD_DDS_SECURITY_DIR;
  const std::array<std::pair<const char*, std::string>, 15> props = {{
      {"dds.sec.auth.library.path", lib + "/libdds_security_auth.so"},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.auth.identity_ca", file_uri(p.identity_ca)},
      {"dds.sec.auth.private_key", file_uri(p.private_key)},
      {"dds.sec.auth.identity_certificate", file_uri(p.certificate)},
      {"dds.sec.access.library.path", lib + "/libdds_security_ac.so"},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.access.permissions_ca", file_uri(p.permissions_ca)},
      {"dds.sec.access.governance", file_uri(p.governance)},
      {"dds.sec.access.permissions", file_uri(p.permissions)},
      {"dds.sec.crypto.library.path", lib + "/libdds_security_crypto.so"},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
  }};
  for (const auto& [name, value] : props) dds_qset_prop(qos, name, value.c_str());
}

void* telemetry_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  return q;
}
// Plan and risk report: reliable, and the latest kept for a monitor that joins later.
void* decision_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  return q;
}
// Commands: reliable, transient-local, keep-last 1 (a writer's one command): one written
// before the controller started reaches it when it does. The type has no key, so every
// writer's samples are one instance: the controller's reader keeps the last 32 of them,
// so that an e-stop is not replaced by another operator's command before it is taken.
void* command_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  return q;
}
void* command_reader_qos() {
  auto* q = static_cast<dds_qos_t*>(command_qos());
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 32);
  return q;
}

}  // namespace

// A reader or writer on one of the topics; <= 0 (and why) when DDS or its security refuses.
int32_t Participant::endpoint(bool writer, const char* topic_name, void* (*make_qos)(), std::string& error) {
  const int32_t t = topic(topic_name, error);
  if (t < 0) return -1;
  dds_qos_t* q = static_cast<dds_qos_t*>(make_qos());
  const dds_entity_t e =
      writer ? dds_create_writer(participant_, t, q, nullptr) : dds_create_reader(participant_, t, q, nullptr);
  dds_delete_qos(q);
  if (e < 0) {
    error = dds_error(std::string("cannot create a ") + (writer ? "writer" : "reader") + " of " + topic_name +
                          (e == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY ? " (its permissions do not allow it)" : ""),
                      e);
    return -1;
  }
  return e;
}

namespace {

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

const char* level_text(planning::RiskLevel l) { return planning::risk_level_name(l); }

}  // namespace

// ---- configuration and security ----

std::string cyclone_config_xml(const DdsParams& p) {
  std::ostringstream x;
  x << "<CycloneDDS><Domain id=\"any\"><General>";
  if (!p.interface.empty())
    x << "<Interfaces><NetworkInterface "
      << (std::isdigit(static_cast<unsigned char>(p.interface[0])) ? "address" : "name") << "=\""
      << xml_escape(p.interface) << "\"/></Interfaces>";
  x << "<AllowMulticast>" << (p.multicast ? "default" : "false") << "</AllowMulticast></General>";
  x << "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>";
  std::stringstream peers(p.peers);
  std::string peer;
  bool any = false;
  while (std::getline(peers, peer, ',')) {
    peer.erase(0, peer.find_first_not_of(' '));
    peer.erase(peer.find_last_not_of(' ') + 1);
    if (peer.empty()) continue;
    if (!any) x << "<Peers>";
    any = true;
    x << "<Peer address=\"" << xml_escape(peer) << "\"/>";
  }
  if (any) x << "</Peers>";
  // Samples past 64 KiB are dropped by CycloneDDS with a warning: an instruction (1023
  // bytes at most) still arrives whole when it is too long, and is refused with its reason.
  x << "</Discovery><Internal><MaxSampleSize>65536B</MaxSampleSize></Internal></Domain></CycloneDDS>";
  return x.str();
}

bool check_security_files(const SecurityFiles& files, std::string& error) {
  const SecurityPaths p = security_paths(files);
  for (const std::string& path :
       {p.identity_ca, p.permissions_ca, p.governance, p.certificate, p.private_key, p.permissions}) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      error =
          "--dds-secure " + files.dir + ": cannot read " + path +
          (std::filesystem::exists(path) ? ""
                                         : " (no such file: make it with `ahead dds-keys --out " + files.dir + "`)");
      return false;
    }
  }
  return true;
}

// ---- Participant ----

Participant::~Participant() { close(); }

namespace {
// The domains this process made, with the participants on each: the last one closed
// deletes its domain, so that CycloneDDS's threads end before the process does (they
// outliving OpenSSL's exit handlers crashed a secure participant's exit).
struct DomainUse {
  dds_entity_t handle = 0;
  int participants = 0;
};
std::mutex g_domains_mutex;
std::map<uint32_t, DomainUse> g_domains;
}  // namespace

void Participant::close() {
  if (participant_ <= 0) return;
  dds_delete(participant_);
  participant_ = telemetry_ = plan_ = risk_ = command_ = 0;
  std::lock_guard lock(g_domains_mutex);
  DomainUse& use = g_domains[domain_id_];
  if (--use.participants == 0) {
    dds_delete(use.handle);
    g_domains.erase(domain_id_);
  }
}

bool Participant::open(const DdsParams& params, const SecurityFiles& security, std::string& error) {
  close();
  domain_id_ = params.domain_id;
  if (security.enabled() && !check_security_files(security, error)) return false;
  // The domain with our configuration; a participant that finds it made joins it.
  std::unique_lock lock(g_domains_mutex);
  DomainUse& use = g_domains[params.domain_id];
  if (use.participants == 0) {
    const std::string config = cyclone_config_xml(params);
    use.handle = dds_create_domain(params.domain_id, config.c_str());
    if (use.handle < 0) {
      error = dds_error("cannot create DDS domain " + std::to_string(params.domain_id) + " with its configuration",
                        use.handle);
      g_domains.erase(params.domain_id);
      return false;
    }
  }
  dds_qos_t* qos = dds_create_qos();
  if (security.enabled()) set_security_qos(qos, security);
  CycloneLog log;
  participant_ = dds_create_participant(params.domain_id, qos, nullptr);
  dds_delete_qos(qos);
  if (participant_ > 0) ++use.participants;
  if (participant_ < 0 && use.participants == 0) {
    dds_delete(use.handle);
    g_domains.erase(params.domain_id);
  }
  lock.unlock();
  if (participant_ < 0) {
    const dds_return_t rc = participant_;
    participant_ = 0;
    error = security.enabled()
                ? "--dds-secure " + security.dir + " (identity " + security.identity +
                      "): DDS Security refused the participant (" + dds_strretcode(rc) +
                      "): " + (log.text().empty() ? "no reason given" : log.text())
                : dds_error("cannot create the DDS participant", rc) + (log.text().empty() ? "" : ": " + log.text());
    return false;
  }
  return true;
}

// Topics are made when first used: with DDS Security a participant may only create the
// topics its permissions name (the monitor has none for commands).
int32_t Participant::topic(const char* name, std::string& error) {
  struct Entry {
    const char* name;
    const dds_topic_descriptor_t* type;
    int32_t Participant::*handle;
  };
  static const Entry kTopics[] = {{kTelemetryTopic, &ahead_msg_dds__Telemetry__desc, &Participant::telemetry_},
                                  {kPlanTopic, &ahead_msg_dds__Plan__desc, &Participant::plan_},
                                  {kRiskReportTopic, &ahead_msg_dds__RiskReport__desc, &Participant::risk_},
                                  {kCommandTopic, &ahead_msg_dds__Command__desc, &Participant::command_}};
  for (const Entry& e : kTopics) {
    if (std::strcmp(name, e.name) != 0) continue;
    int32_t& handle = this->*e.handle;
    if (handle > 0) return handle;
    handle = dds_create_topic(participant_, e.type, e.name, nullptr, nullptr);
    if (handle < 0) {
      error = dds_error(std::string("cannot create the DDS topic ") + name +
                            (handle == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY ? " (not permitted for this identity)" : ""),
                        handle);
      handle = 0;
      return -1;
    }
    return handle;
  }
  error = std::string("no topic ") + name;
  return -1;
}

// ---- samples ----
namespace {

const char* primitive_name(const planning::Primitive& p) { return planning::action_name(p.action); }

void fill_telemetry(const TelemetryRecord& r, bool secure, ahead_msg_dds__Telemetry_& t,
                    std::array<ahead_msg_dds__StageTime_, rt::Executive::kMaxStages>& stages) {
  std::memset(&t, 0, sizeof t);
  t.stamp_ns = r.stamp_ns;
  t.tick = r.tick;
  t.x_m = r.odometry.pose.x_m;
  t.y_m = r.odometry.pose.y_m;
  t.yaw_rad = r.odometry.pose.yaw_rad;
  t.linear_mps = r.odometry.linear_mps;
  t.angular_radps = r.odometry.angular_radps;
  t.command_linear_mps = r.command.linear_mps;
  t.command_angular_radps = r.command.angular_radps;
  t.failsafe_state = static_cast<uint8_t>(r.failsafe_state);
  copy_text(t.failsafe_state_name, failsafe_state_name(r.failsafe_state));
  copy_text(t.failsafe_reason, r.failsafe_transitions > 0 ? failsafe_reason_name(r.last_transition.reason) : "none");
  t.failsafe_since_ns = r.failsafe_transitions > 0 ? r.last_transition.t_ns : 0;
  t.failsafe_transitions = r.failsafe_transitions;
  t.operator_estop = r.operator_estop;
  t.operator_hold = r.operator_hold;
  for (uint32_t i = 0; i < r.stage_count; ++i) {
    ahead_msg_dds__StageTime_& s = stages[i];
    copy_text(s.name, r.stage_names[i] != nullptr ? r.stage_names[i] : "?");
    s.last_ns = r.stage_last_ns[i];
    s.worst_ns = r.stage_worst_ns[i];
    s.misses = r.stage_misses[i];
  }
  t.stages._buffer = stages.data();
  t.stages._length = t.stages._maximum = r.stage_count;
  t.stages._release = false;
  t.tick_last_ns = r.tick_ns;
  t.tick_worst_ns = r.tick_worst_ns;
  t.deadline_misses = r.deadline_misses;
  t.cycle_slips = r.cycle_slips;
  copy_text(t.primitive, r.has_primitive ? primitive_name(r.primitive) : "");
  t.primitive_value = r.has_primitive ? r.primitive.value : 0.0f;
  t.selected_path = r.selected_path;
  t.plan_context = r.plan_context;
  t.fallbacks = r.fallbacks;
  t.fallback_ticks = r.fallback_ticks;
  t.reflex_ticks = r.reflex_ticks;
  t.has_base = r.base.battery_v >= 0.0f;
  copy_text(t.base_state, hal::base_state_name(r.base.state));
  t.base_fault_bits = r.base.fault_bits;
  t.base_mode = r.base.control_mode;
  t.battery_v = r.base.battery_v;
  t.secure = secure;
  t.last_command_seq = r.last_command_seq;
  copy_text(t.last_command, r.last_command_seq != 0 ? command_code_name(r.last_command_code) : "");
  t.last_command_result = static_cast<uint8_t>(r.last_command_result);
  copy_text(t.last_command_reason, command_result_name(r.last_command_result));
  t.commands_accepted = r.commands_accepted;
  t.commands_rejected = r.commands_rejected;
  t.telemetry_dropped = r.telemetry_dropped;
  t.decisions_dropped = r.decisions_dropped;
}

struct RiskReportBuffers {
  std::array<ahead_msg_dds__PathRisk_, kMaxPaths> paths{};
  std::array<std::array<ahead_msg_dds__RiskEvent_, kMaxEventsPerPath>, kMaxPaths> events{};
};

void fill_risk_report(const DecisionRecord& d, ahead_msg_dds__RiskReport_& r, RiskReportBuffers& b) {
  std::memset(&r, 0, sizeof r);
  r.stamp_ns = d.context_stamp_ns;
  r.context_id = d.context_id;
  copy_text(r.reason, planning::decision_reason_name(d.reason));
  for (size_t k = 0; k < d.options.size(); ++k) {
    const planning::PathOption& o = d.options[k];
    ahead_msg_dds__PathRisk_& p = b.paths[k];
    std::memset(&p, 0, sizeof p);
    p.path_id = static_cast<uint8_t>(k);
    copy_text(p.direction, o.path.direction.view());
    copy_text(p.level, level_text(o.summary.level));
    p.static_obstacles = o.summary.sources[0];
    p.movable_obstacles = o.summary.sources[1];
    p.dynamic_obstacles = o.summary.sources[2];
    for (size_t i = 0; i < 4; ++i) p.level_probability[i] = o.summary.level_probability[i];
    const size_t n = std::min(o.events.size(), b.events[k].size());
    for (size_t e = 0; e < n; ++e) {
      const planning::RiskEvent& in = o.events[e];
      ahead_msg_dds__RiskEvent_& out = b.events[k][e];
      out.id = in.id;
      copy_text(out.level, level_text(in.level));
      copy_text(out.source, planning::obstacle_source_name(in.source));
      out.t_start_s = in.t_start_s;
      out.t_end_s = in.t_end_s;
      out.s_start_m = in.s_start_m;
      out.s_end_m = in.s_end_m;
      out.peak = in.peak;
      copy_text(out.description, in.description.view());
    }
    p.events._buffer = b.events[k].data();
    p.events._length = p.events._maximum = static_cast<uint32_t>(n);
    p.events._release = false;
  }
  r.paths._buffer = b.paths.data();
  r.paths._length = r.paths._maximum = static_cast<uint32_t>(d.options.size());
  r.paths._release = false;
}

void fill_plan(const DecisionRecord& d, ahead_msg_dds__Plan_& p,
               std::array<ahead_msg_dds__Primitive_, kMaxScriptPrimitives>& script) {
  std::memset(&p, 0, sizeof p);
  p.stamp_ns = d.stamp_ns;
  p.context_id = d.context_id;
  const bool stop = d.brain.context_id == d.context_id && d.brain.kind == planning::BrainDecision::Kind::kStop;
  copy_text(p.choice, stop ? "stop" : "path");
  p.path_index = d.path_index;
  if (d.path_index >= 0) copy_text(p.direction, d.options[static_cast<size_t>(d.path_index)].path.direction.view());
  copy_text(p.reason, planning::decision_reason_name(d.reason));
  copy_text(p.brain_reason, d.brain_reason.text.view());
  const size_t n = std::min(d.script.size(), script.size());
  for (size_t i = 0; i < n; ++i) {
    copy_text(script[i].action, primitive_name(d.script[i]));
    script[i].value = d.script[i].value;
  }
  p.script._buffer = script.data();
  p.script._length = p.script._maximum = static_cast<uint32_t>(n);
  p.script._release = false;
  p.decision_latency_s = rt::ns_to_s(d.stamp_ns - d.context_stamp_ns);
}

}  // namespace

nlohmann::json telemetry_json(const void* sample) {
  const auto& t = *static_cast<const ahead_msg_dds__Telemetry_*>(sample);
  nlohmann::json stages = nlohmann::json::array();
  for (uint32_t i = 0; i < t.stages._length; ++i) {
    const ahead_msg_dds__StageTime_& s = t.stages._buffer[i];
    stages.push_back({{"name", s.name},
                      {"last_us", s.last_ns < 0 ? nlohmann::json(nullptr) : nlohmann::json(s.last_ns * 1e-3)},
                      {"worst_us", s.worst_ns * 1e-3},
                      {"misses", s.misses}});
  }
  nlohmann::json j = {{"topic", "telemetry"},
                      {"t_s", rt::ns_to_s(t.stamp_ns)},
                      {"tick", t.tick},
                      {"pose", {t.x_m, t.y_m, t.yaw_rad}},
                      {"velocity", {t.linear_mps, t.angular_radps}},
                      {"command", {t.command_linear_mps, t.command_angular_radps}},
                      {"failsafe",
                       {{"state", t.failsafe_state_name},
                        {"reason", t.failsafe_reason},
                        {"since_s", rt::ns_to_s(t.failsafe_since_ns)},
                        {"transitions", t.failsafe_transitions},
                        {"operator_estop", t.operator_estop},
                        {"operator_hold", t.operator_hold}}},
                      {"stages", stages},
                      {"tick_us", t.tick_last_ns * 1e-3},
                      {"tick_worst_us", t.tick_worst_ns * 1e-3},
                      {"deadline_misses", t.deadline_misses},
                      {"cycle_slips", t.cycle_slips},
                      {"primitive", {{"action", t.primitive}, {"value", t.primitive_value}}},
                      {"selected_path", t.selected_path},
                      {"plan_context", t.plan_context},
                      {"fallbacks", t.fallbacks},
                      {"fallback_ticks", t.fallback_ticks},
                      {"reflex_ticks", t.reflex_ticks},
                      {"secure", t.secure},
                      {"command_ack",
                       {{"seq", t.last_command_seq},
                        {"command", t.last_command},
                        {"result", t.last_command_result},
                        {"reason", t.last_command_reason}}},
                      {"commands_accepted", t.commands_accepted},
                      {"commands_rejected", t.commands_rejected},
                      {"telemetry_dropped", t.telemetry_dropped},
                      {"decisions_dropped", t.decisions_dropped}};
  if (t.has_base)
    j["base"] = {
        {"state", t.base_state}, {"fault_bits", t.base_fault_bits}, {"mode", t.base_mode}, {"battery_v", t.battery_v}};
  else
    j["base"] = {{"state", t.base_state}, {"fault_bits", t.base_fault_bits}};
  return j;
}

nlohmann::json plan_json(const void* sample) {
  const auto& p = *static_cast<const ahead_msg_dds__Plan_*>(sample);
  nlohmann::json script = nlohmann::json::array();
  for (uint32_t i = 0; i < p.script._length; ++i)
    script.push_back({{"action", p.script._buffer[i].action}, {"value", p.script._buffer[i].value}});
  return {{"topic", "plan"},
          {"t_s", rt::ns_to_s(p.stamp_ns)},
          {"context_id", p.context_id},
          {"choice", p.choice},
          {"path_index", p.path_index},
          {"direction", p.direction},
          {"reason", p.reason},
          {"brain_reason", p.brain_reason},
          {"script", script},
          {"decision_latency_s", p.decision_latency_s}};
}

nlohmann::json risk_report_json(const void* sample) {
  const auto& r = *static_cast<const ahead_msg_dds__RiskReport_*>(sample);
  nlohmann::json paths = nlohmann::json::array();
  for (uint32_t k = 0; k < r.paths._length; ++k) {
    const ahead_msg_dds__PathRisk_& p = r.paths._buffer[k];
    nlohmann::json events = nlohmann::json::array();
    for (uint32_t e = 0; e < p.events._length; ++e) {
      const ahead_msg_dds__RiskEvent_& v = p.events._buffer[e];
      events.push_back({{"id", v.id},
                        {"level", v.level},
                        {"source", v.source},
                        {"t_s", {v.t_start_s, v.t_end_s}},
                        {"s_m", {v.s_start_m, v.s_end_m}},
                        {"peak", v.peak},
                        {"description", v.description}});
    }
    paths.push_back(
        {{"path", p.path_id},
         {"direction", p.direction},
         {"level", p.level},
         {"sources",
          {{"static", p.static_obstacles}, {"movable", p.movable_obstacles}, {"dynamic", p.dynamic_obstacles}}},
         {"level_probability",
          {p.level_probability[0], p.level_probability[1], p.level_probability[2], p.level_probability[3]}},
         {"events", events}});
  }
  return {{"topic", "risk_report"},
          {"t_s", rt::ns_to_s(r.stamp_ns)},
          {"context_id", r.context_id},
          {"reason", r.reason},
          {"paths", paths}};
}

// ---- ControllerBridge ----

bool ControllerBridge::start(const DdsParams& params, const SecurityFiles& security, TelemetryRing& telemetry,
                             DecisionRing& decisions, OperatorInbox& inbox, std::string& error) {
  stop();
  if (!participant_.open(params, security, error)) return false;
  const dds_entity_t p = participant_.handle();
  if ((telemetry_writer_ = participant_.endpoint(true, kTelemetryTopic, telemetry_qos, error)) < 0 ||
      (plan_writer_ = participant_.endpoint(true, kPlanTopic, decision_qos, error)) < 0 ||
      (risk_writer_ = participant_.endpoint(true, kRiskReportTopic, decision_qos, error)) < 0 ||
      (command_reader_ = participant_.endpoint(false, kCommandTopic, command_reader_qos, error)) < 0) {
    participant_.close();
    return false;
  }
  waitset_ = dds_create_waitset(p);
  const dds_entity_t readable = dds_create_readcondition(command_reader_, DDS_ANY_STATE);
  dds_waitset_attach(waitset_, readable, 0);
  telemetry_ = &telemetry;
  decisions_ = &decisions;
  inbox_ = &inbox;
  secure_ = security.enabled();
  if (secure_) {
    spdlog::info("DDS: domain {}, DDS Security on (identity {}): commands from permitted participants only",
                 params.domain_id, security.identity);
  } else {
    spdlog::warn("DDS: domain {}, no DDS Security: only estop commands are accepted (--dds-secure DIR for the others)",
                 params.domain_id);
  }
  stopping_ = false;
  thread_ = std::thread([this] { run(); });
  return true;
}

void ControllerBridge::stop() {
  if (thread_.joinable()) {
    stopping_ = true;
    thread_.join();
    write_rings();  // what the loop pushed last
  }
  participant_.close();
  telemetry_ = nullptr;
  decisions_ = nullptr;
  inbox_ = nullptr;
}

BridgeCounts ControllerBridge::counts() const {
  return {telemetry_written_.load(), decisions_written_.load(), commands_received_.load(),
          commands_refused_.load(),  inbox_full_.load(),        write_errors_.load()};
}

void ControllerBridge::run() noexcept {
  try {
    while (!stopping_.load(std::memory_order_acquire)) {
      dds_waitset_wait(waitset_, nullptr, 0, DDS_MSECS(5));
      take_commands();
      write_rings();
    }
  } catch (const std::exception& e) {  // a failed allocation: telemetry ends, the loop goes on
    spdlog::error("DDS: the bridge thread stopped: {}", e.what());
  }
}

void ControllerBridge::take_commands() {
  constexpr size_t kBatch = 8;
  void* samples[kBatch] = {};
  dds_sample_info_t infos[kBatch];
  const dds_return_t n = dds_take(command_reader_, samples, infos, kBatch, kBatch);
  for (dds_return_t i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto& c = *static_cast<const ahead_msg_dds__Command_*>(samples[i]);
    const std::string_view text = c.text != nullptr ? std::string_view(c.text) : std::string_view();
    commands_received_.fetch_add(1, std::memory_order_relaxed);
    OperatorCommand command;
    command.seq = c.seq;
    command.code = c.code;
    command.verdict = check_command(c.code, c.domain_id, text, secure_, participant_.domain_id());
    command.text.assign(text);  // truncated when too long (refused then)
    if (command.verdict != CommandResult::kAccepted) {
      commands_refused_.fetch_add(1, std::memory_order_relaxed);
      spdlog::warn("DDS: command {} ({}, {} bytes of text, domain {}) {}", c.seq, command_code_name(c.code),
                   text.size(), c.domain_id, command_result_name(command.verdict));
    } else {
      spdlog::info("DDS: command {} ({}) handed to the loop", c.seq, command_code_name(c.code));
    }
    if (!inbox_->try_push(command)) {
      inbox_full_.fetch_add(1, std::memory_order_relaxed);
      spdlog::warn("DDS: command {} ({}) lost: the loop has not taken the earlier ones", c.seq,
                   command_code_name(c.code));
    }
  }
  if (n > 0) dds_return_loan(command_reader_, samples, n);
}

void ControllerBridge::write_rings() {
  TelemetryRecord record;
  bool any = false;
  while (telemetry_->try_pop(record)) any = true;  // the newest only: the topic keeps one
  if (any) {
    ahead_msg_dds__Telemetry_ t;
    std::array<ahead_msg_dds__StageTime_, rt::Executive::kMaxStages> stages{};
    fill_telemetry(record, secure_, t, stages);
    if (dds_write(telemetry_writer_, &t) < 0)
      write_errors_.fetch_add(1);
    else
      telemetry_written_.fetch_add(1);
  }
  while (decisions_->try_pop(decision_)) {
    RiskReportBuffers buffers;
    ahead_msg_dds__RiskReport_ r;
    fill_risk_report(decision_, r, buffers);
    ahead_msg_dds__Plan_ p;
    std::array<ahead_msg_dds__Primitive_, kMaxScriptPrimitives> script{};
    fill_plan(decision_, p, script);
    const bool ok = dds_write(risk_writer_, &r) >= 0 && dds_write(plan_writer_, &p) >= 0;
    if (ok)
      decisions_written_.fetch_add(1);
    else
      write_errors_.fetch_add(1);
  }
}

// ---- Client ----

Client::~Client() = default;

bool Client::open(const DdsParams& params, const SecurityFiles& security, bool command_writer, std::string& error) {
  if (!participant_.open(params, security, error)) return false;
  const dds_entity_t p = participant_.handle();
  if ((telemetry_reader_ = participant_.endpoint(false, kTelemetryTopic, telemetry_qos, error)) < 0 ||
      (plan_reader_ = participant_.endpoint(false, kPlanTopic, decision_qos, error)) < 0 ||
      (risk_reader_ = participant_.endpoint(false, kRiskReportTopic, decision_qos, error)) < 0 ||
      (command_writer && (command_writer_ = participant_.endpoint(true, kCommandTopic, command_qos, error)) < 0)) {
    if (security.enabled()) error = "identity " + security.identity + ": " + error;
    command_writer_ = 0;
    participant_.close();
    return false;
  }
  waitset_ = dds_create_waitset(p);
  for (const dds_entity_t r : {telemetry_reader_, plan_reader_, risk_reader_})
    dds_waitset_attach(waitset_, dds_create_readcondition(r, DDS_ANY_STATE), 0);
  return true;
}

std::vector<nlohmann::json> Client::take(int64_t timeout_ns) {
  std::vector<nlohmann::json> out;
  dds_waitset_wait(waitset_, nullptr, 0, timeout_ns);
  const std::array<std::pair<dds_entity_t, nlohmann::json (*)(const void*)>, 3> readers = {
      {{risk_reader_, risk_report_json}, {plan_reader_, plan_json}, {telemetry_reader_, telemetry_json}}};
  for (const auto& [reader, to_json] : readers) {
    constexpr size_t kBatch = 16;
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
    for (dds_return_t i = 0; i < n; ++i)
      if (infos[i].valid_data) out.push_back(to_json(samples[i]));
    if (n > 0) dds_return_loan(reader, samples, n);
  }
  return out;
}

bool Client::send_raw(uint32_t seq, uint8_t code, uint32_t domain_id, std::string_view text, std::string& error) {
  if (command_writer_ <= 0) {
    error = "this client has no command writer";
    return false;
  }
  std::string owned(text);
  ahead_msg_dds__Command_ c{};
  c.seq = seq;
  c.code = code;
  c.domain_id = domain_id;
  c.text = owned.data();
  const dds_return_t rc = dds_write(command_writer_, &c);
  if (rc < 0) {
    error = dds_error("cannot write the command", rc);
    return false;
  }
  return true;
}

uint32_t Client::controllers_matched() const {
  dds_subscription_matched_status_t s{};
  return dds_get_subscription_matched_status(telemetry_reader_, &s) == DDS_RETCODE_OK ? s.current_count : 0;
}

uint32_t Client::command_readers_matched() const {
  if (command_writer_ <= 0) return 0;
  dds_publication_matched_status_t s{};
  return dds_get_publication_matched_status(command_writer_, &s) == DDS_RETCODE_OK ? s.current_count : 0;
}

}  // namespace ahead::firmware::dds
