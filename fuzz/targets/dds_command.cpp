// An operator command as the DDS reader thread gets it (firmware_like/operator_commands):
// byte 0 the code, byte 1 bit 0 "secure", bytes 2-5 the domain id (little endian), the
// rest the text. The check's verdict holds its contract (accepted: a known code, text
// where and only where it belongs, within the capacity, for this domain, and without
// security only an e-stop), and the loop's state changes only for an accepted command.
#include <cstdint>
#include <cstring>
#include <string_view>

#include "firmware_like/operator_commands.hpp"
#include "fuzz/fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::firmware;
  if (size < 6) return 0;
  constexpr uint32_t kOwnDomain = 7;
  const uint8_t code = data[0];
  const bool secure = (data[1] & 1) != 0;
  uint32_t domain = 0;
  std::memcpy(&domain, data + 2, 4);
  domain %= 16;  // the own domain is reachable
  const std::string_view text(reinterpret_cast<const char*>(data + 6), size - 6);
  const CommandResult verdict = check_command(code, domain, text, secure, kOwnDomain);
  if (verdict == CommandResult::kAccepted) {
    FUZZ_CHECK(code >= 1 && code <= 5, "an unknown code accepted");
    FUZZ_CHECK((code == static_cast<uint8_t>(CommandCode::kInstruction)) == !text.empty(), "text where none belongs");
    FUZZ_CHECK(text.size() <= OperatorCommand::kMaxInstructionBytes, "an instruction past the capacity");
    FUZZ_CHECK(domain == kOwnDomain, "another domain's command accepted");
    FUZZ_CHECK(secure || code == static_cast<uint8_t>(CommandCode::kEstop), "accepted without security");
  }
  FUZZ_CHECK(std::string_view(command_result_name(verdict)) != "?", "a verdict without a reason");
  OperatorCommand command;
  command.seq = 5;
  command.code = code;
  command.verdict = verdict;
  command.text.assign(text);
  for (const bool brain : {false, true}) {
    OperatorState state;
    state.hold = true;  // from an earlier stop
    apply_command(command, brain, state);
    FUZZ_CHECK(state.accepted + state.rejected == 1 && state.last_seq == 5, "every command counted once");
    if (state.last_result != CommandResult::kAccepted) {
      FUZZ_CHECK(state.hold && !state.estop && !state.clear_requested && !state.instruction_changed,
                 "a refused command changed the loop's state");
    } else if (state.instruction_changed) {
      FUZZ_CHECK(brain && state.instruction.view() == text, "an instruction to no Brain, or not the one sent");
    }
  }
  return 0;
}
