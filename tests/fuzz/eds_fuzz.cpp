// The EDS reader and the boot check on arbitrary bytes: every text is an EDS or an error that
// names the file, never a crash, a hang or a sanitizer report. An accepted file keeps what the
// reader promises (objects sorted, every sub-object under an ARRAY or RECORD whose SubNumber
// counts it, sizes known for every VAR), and the check of the default boot against it runs to
// the end with refusals that name the node.
#include <cstdint>
#include <string>
#include <string_view>

#include "gantry/canopen/eds.hpp"
#include "gantry/canopen/eds_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace eds = gantry::canopen::eds;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const eds::ParseResult r = eds::parse(text, "fuzz.eds");
  if (!r.ok()) {
    if (r.error->message().rfind("fuzz.eds", 0) != 0) __builtin_trap();
    if (r.error->line < 0 || static_cast<std::size_t>(r.error->line) > size + 1) __builtin_trap();
    return 0;
  }
  const auto& objects = r.eds.objects;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const eds::Object& o = objects[i];
    if (i > 0 && objects[i - 1].index > o.index) __builtin_trap();
    if (o.parameter_name.empty()) __builtin_trap();
    if (o.is_sub) {
      const eds::Object* parent = r.eds.find_object(o.index);
      if (!parent || !parent->sub_number || parent->is_variable()) __builtin_trap();
      if (r.eds.find(o.index, o.subindex) != &o) __builtin_trap();
    } else if (o.sub_number) {
      if (r.eds.sub_count(o.index) != *o.sub_number) __builtin_trap();
    } else if (!o.access || !eds::data_type_known(o.data_type)) {
      __builtin_trap();
    }
  }
  gantry::canopen::DriveSetup setup;
  setup.vendor_writes = {{0x2000, 1, 5, 1}};
  for (const std::string& refusal : gantry::canopen::check_boot_against_eds(r.eds, setup)) {
    if (refusal.rfind("node 1: ", 0) != 0) __builtin_trap();
  }
  return 0;
}
