// `ahead dds-keys --out DIR`: DDS Security's files for the controller and its operators
// (the SROS2 model, with openssl): an identity CA and a permissions CA, a governance
// document and per identity a key, a certificate and a permissions document, both
// documents signed (S/MIME) by the permissions CA. The layout is what --dds-secure reads
// (firmware_like/dds/dds_bridge.hpp); docs/dds.md says what each role may do.
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <string>
#include <vector>

#include "firmware_like/dds/dds_bridge.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

namespace fs = std::filesystem;
namespace dds = firmware::dds;

struct KeysCliOptions {
  std::string out;
  std::vector<std::string> identities = {"controller", "operator", "monitor"};
  int days = 365;
  std::string valid_from, valid_until;  // permissions validity, UTC "YYYY-MM-DDTHH:MM:SS"
  bool force = false;
};

// What each role may publish and subscribe (every other topic: denied).
struct Role {
  const char* name;
  std::vector<const char*> publish, subscribe;
};
const std::vector<Role>& roles() {
  static const std::vector<Role> r = {
      {"controller", {dds::kTelemetryTopic, dds::kPlanTopic, dds::kRiskReportTopic}, {dds::kCommandTopic}},
      {"operator", {dds::kCommandTopic}, {dds::kTelemetryTopic, dds::kPlanTopic, dds::kRiskReportTopic}},
      {"monitor", {}, {dds::kTelemetryTopic, dds::kPlanTopic, dds::kRiskReportTopic}},
  };
  return r;
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Runs openssl with these arguments (its output kept for the error).
bool openssl(const std::string& args, const fs::path& log, std::string& error) {
  const std::string cmd = "openssl " + args + " >>" + quote(log.string()) + " 2>&1";
  const int status = std::system(cmd.c_str());
  if (status == 0) return true;
  std::ifstream in(log);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.size() > 600) text = text.substr(text.size() - 600);
  error = "openssl " + args.substr(0, args.find(' ')) + " failed" +
          (WIFEXITED(status) && WEXITSTATUS(status) == 127 ? " (is openssl installed?)" : "") + ": " + text;
  return false;
}

bool write_file(const fs::path& path, const std::string& text, std::string& error) {
  std::ofstream out(path);
  out << text;
  if (!out) error = "cannot write " + path.string();
  return static_cast<bool>(out);
}

std::string utc(std::chrono::system_clock::time_point t) {
  const std::time_t s = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &tm);
  return text;
}

const char* kDomains = "<domains><id_range><min>0</min><max>230</max></id_range></domains>";

std::string topic_rule(const char* expression, bool read_control, bool write_control) {
  return std::string("      <topic_rule>\n        <topic_expression>") + expression +
         "</topic_expression>\n"
         "        <enable_discovery_protection>true</enable_discovery_protection>\n"
         "        <enable_liveliness_protection>true</enable_liveliness_protection>\n"
         "        <enable_read_access_control>" +
         (read_control ? "true" : "false") + "</enable_read_access_control>\n        <enable_write_access_control>" +
         (write_control ? "true" : "false") +
         "</enable_write_access_control>\n"
         "        <metadata_protection_kind>ENCRYPT</metadata_protection_kind>\n"
         "        <data_protection_kind>ENCRYPT</data_protection_kind>\n      </topic_rule>\n";
}

// Only authenticated participants join; commands: only permitted writers and readers;
// the controller's topics: only permitted writers (no forged telemetry), any reader.
std::string governance_xml() {
  return std::string(
             "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
             "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
             "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
             "omg_shared_ca_governance.xsd\">\n  <domain_access_rules>\n    <domain_rule>\n      ") +
         kDomains +
         "\n      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
         "      <enable_join_access_control>true</enable_join_access_control>\n"
         "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
         "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
         "      <rtps_protection_kind>SIGN</rtps_protection_kind>\n      <topic_access_rules>\n" +
         topic_rule(dds::kCommandTopic, true, true) + topic_rule("rt/ahead/*", false, true) +
         topic_rule("*", false, false) +
         "      </topic_access_rules>\n    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
}

std::string topics_xml(const char* kind, const std::vector<const char*>& topics) {
  if (topics.empty()) return {};
  std::string x = std::string("<") + kind + "><topics>";
  for (const char* t : topics) x += std::string("<topic>") + t + "</topic>";
  return x + "</topics></" + kind + ">";
}

std::string permissions_xml(const std::string& name, const std::string& subject, const Role& role,
                            const std::string& from, const std::string& until) {
  std::string rule;
  if (!role.publish.empty() || !role.subscribe.empty())
    rule = std::string("      <allow_rule>") + kDomains + topics_xml("publish", role.publish) +
           topics_xml("subscribe", role.subscribe) + "</allow_rule>\n";
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
         "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
         "omg_shared_ca_permissions.xsd\">\n  <permissions>\n    <grant name=\"" +
         name + "\">\n      <subject_name>" + subject + "</subject_name>\n      <validity><not_before>" + from +
         "</not_before><not_after>" + until + "</not_after></validity>\n" + rule +
         "      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
}

const char* kOpensslConfig =
    "[ req ]\ndistinguished_name = dn\nprompt = no\n[ dn ]\nCN = unused\n"
    "[ v3_ca ]\nbasicConstraints = critical, CA:true\nkeyUsage = critical, keyCertSign, cRLSign, digitalSignature\n"
    "subjectKeyIdentifier = hash\n"
    "[ v3_leaf ]\nbasicConstraints = critical, CA:false\nkeyUsage = critical, digitalSignature, keyAgreement\n"
    "subjectKeyIdentifier = hash\nauthorityKeyIdentifier = keyid\n";

int fail(const std::string& message) {
  std::fprintf(stderr, "ahead dds-keys: %s\n", message.c_str());
  return kExitBadInput;
}

int run_keys(const KeysCliOptions& o) {
  // Names: NAME (its role) or NAME:ROLE.
  struct Identity {
    std::string name;
    const Role* role;
  };
  std::vector<Identity> identities;
  for (const std::string& spec : o.identities) {
    const size_t colon = spec.find(':');
    const std::string name = spec.substr(0, colon),
                      role_name = colon == std::string::npos ? spec : spec.substr(colon + 1);
    const Role* role = nullptr;
    for (const Role& r : roles())
      if (role_name == r.name) role = &r;
    if (role == nullptr) return fail("--identities " + spec + ": the role must be controller, operator or monitor");
    if (name.empty() ||
        name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") != std::string::npos)
      return fail("--identities " + spec + ": a name is letters, digits, '_' and '-'");
    identities.push_back({name, role});
  }
  const auto is_utc = [](const std::string& t) {
    return t.empty() || std::regex_match(t, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d)"));
  };
  if (!is_utc(o.valid_from) || !is_utc(o.valid_until))
    return fail("--valid-from / --valid-until: UTC as YYYY-MM-DDTHH:MM:SS, e.g. 2027-01-31T12:00:00");
  const fs::path dir(o.out);
  std::error_code ec;
  if (fs::exists(dir / "identity_ca.pem")) {
    if (!o.force) return fail(o.out + " holds keys already (--force replaces them all)");
    // What dds-keys made, and every identity signed by the old CAs; nothing else.
    for (const char* f : {"identity_ca.pem", "permissions_ca.pem", "governance.xml", "governance.p7s", "private"})
      fs::remove_all(dir / f, ec);
    std::vector<fs::path> old_identities;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
      if (e.is_directory() && fs::exists(e.path() / "cert.pem") && fs::exists(e.path() / "permissions.p7s"))
        old_identities.push_back(e.path());
    }
    for (const fs::path& p : old_identities) fs::remove_all(p, ec);
  }
  fs::create_directories(dir / "private", ec);
  if (ec) return fail("cannot create " + (dir / "private").string() + ": " + ec.message());
  fs::permissions(dir / "private", fs::perms::owner_all, ec);
  const fs::path log = dir / "private" / "openssl.log";
  fs::remove(log, ec);
  const fs::path cnf = dir / "private" / "openssl.cnf";
  std::string error;
  if (!write_file(cnf, kOpensslConfig, error)) return fail(error);
  const auto now = std::chrono::system_clock::now();
  const std::string from = o.valid_from.empty() ? utc(now - std::chrono::hours(1)) : o.valid_from;
  const std::string until = o.valid_until.empty() ? utc(now + std::chrono::hours(24) * o.days) : o.valid_until;
  if (from >= until) return fail("the permissions would never be valid: " + from + " is not before " + until);
  const std::string days = std::to_string(o.days);
  const auto key = [&](const fs::path& path) {
    return openssl("genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out " + quote(path.string()), log,
                   error);
  };
  const auto sign = [&](const fs::path& in, const fs::path& out) {
    return openssl("smime -sign -text -in " + quote(in.string()) + " -out " + quote(out.string()) + " -signer " +
                       quote((dir / "permissions_ca.pem").string()) + " -inkey " +
                       quote((dir / "private" / "permissions_ca.key").string()),
                   log, error);
  };
  // The two CAs.
  for (const auto& [file, cn] :
       {std::pair{"identity_ca", "AHead Identity CA"}, std::pair{"permissions_ca", "AHead Permissions CA"}}) {
    const fs::path k = dir / "private" / (std::string(file) + ".key");
    if (!key(k) ||
        !openssl("req -x509 -new -sha256 -days " + days + " -key " + quote(k.string()) + " -config " +
                     quote(cnf.string()) + " -extensions v3_ca -subj " + quote(std::string("/O=AHead/CN=") + cn) +
                     " -out " + quote((dir / (std::string(file) + ".pem")).string()),
                 log, error))
      return fail(error);
  }
  if (!write_file(dir / "governance.xml", governance_xml(), error) ||
      !sign(dir / "governance.xml", dir / "governance.p7s"))
    return fail(error);
  for (const Identity& id : identities) {
    const fs::path d = dir / id.name;
    fs::create_directories(d, ec);
    if (ec) return fail("cannot create " + d.string() + ": " + ec.message());
    const std::string subject = "CN=" + id.name + ",O=AHead";  // RFC 2253 order of "/O=AHead/CN=name"
    if (!key(d / "key.pem") ||
        !openssl("req -new -key " + quote((d / "key.pem").string()) + " -subj " + quote("/O=AHead/CN=" + id.name) +
                     " -out " + quote((d / "request.csr").string()),
                 log, error) ||
        !openssl("x509 -req -sha256 -days " + days + " -in " + quote((d / "request.csr").string()) + " -CA " +
                     quote((dir / "identity_ca.pem").string()) + " -CAkey " +
                     quote((dir / "private" / "identity_ca.key").string()) + " -CAcreateserial -CAserial " +
                     quote((dir / "private" / "identity_ca.srl").string()) + " -extfile " + quote(cnf.string()) +
                     " -extensions v3_leaf -out " + quote((d / "cert.pem").string()),
                 log, error))
      return fail(error);
    fs::remove(d / "request.csr", ec);
    fs::permissions(d / "key.pem", fs::perms::owner_read | fs::perms::owner_write, ec);
    if (!write_file(d / "permissions.xml", permissions_xml(id.name, subject, *id.role, from, until), error) ||
        !sign(d / "permissions.xml", d / "permissions.p7s"))
      return fail(error);
    std::string why;
    if (!dds::check_security_files({o.out, id.name}, why)) return fail(why);
    std::printf("%s (%s): %s\n", id.name.c_str(), id.role->name, d.string().c_str());
  }
  std::printf("DDS Security in %s: permissions valid %s .. %s UTC; keep %s to yourself (the CAs' keys)\n",
              o.out.c_str(), from.c_str(), until.c_str(), (dir / "private").string().c_str());
  return kExitOk;
}

}  // namespace

void add_dds_keys_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<KeysCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "dds-keys",
      "Create DDS Security files for --dds-secure (openssl): CAs, identities and signed governance and permissions "
      "documents; roles: controller (publishes telemetry, reads commands), operator (sends commands), monitor (reads)");
  cmd->add_option("--out", o->out, "Folder to write")->required();
  cmd->add_option("--identities", o->identities, "Identities to make: ROLE or NAME:ROLE")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--days", o->days, "Validity of the certificates and permissions, days")
      ->capture_default_str()
      ->check(CLI::Range(1, 36500));
  cmd->add_option("--valid-from", o->valid_from,
                  "Permissions valid from (UTC, YYYY-MM-DDTHH:MM:SS; default: an hour ago)");
  cmd->add_option("--valid-until", o->valid_until, "Permissions valid until (UTC; default: --days from now)");
  cmd->add_flag("--force", o->force, "Replace the keys in --out (the whole folder: every identity of the old CAs)");
  cmd->callback([o, &exit_code] { exit_code = run_keys(*o); });
}

}  // namespace ahead::cli
