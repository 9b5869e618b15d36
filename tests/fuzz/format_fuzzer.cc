// libFuzzer harness: a file through DetectFormat and ReadDataset, compared
// with the stream parsers.
// Invariants: tests/fuzz/harnesses.h. Run: scripts/fuzz.sh
// (docs/reliability.md).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "tests/fuzz/harnesses.h"

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  splam::fuzz::QuietLogging();
  splam::fuzz::SetKnownIssueChecksFromEnvironment();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  static const splam::fuzz::ScratchFile scratch("format");
  const std::string failure = splam::fuzz::CheckFormat(input, scratch.path());
  if (!failure.empty()) {
    std::fprintf(stderr, "splam fuzz invariant violated: %s\n",
                 failure.c_str());
    std::abort();
  }
  return 0;
}
