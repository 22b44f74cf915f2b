#include "gantry/config/drive_eds.hpp"

#include <cstdio>

#include "gantry/canopen/eds_check.hpp"
#include "gantry/config/drive_setup.hpp"

namespace gantry::daemon::config {

std::vector<std::string> resolve_vendor_writes(DriveFileConfig& d, const canopen::eds::Eds& eds,
                                               const std::string& source) {
  std::vector<std::string> refusals;
  for (VendorWriteConfig& w : d.sdo) {
    char head[128];
    std::snprintf(head, sizeof head, "node %u: %s:%d: [[drives.%u.sdo]] 0x%04X:%02X", d.node_id,
                  source.c_str(), w.line, d.node_id, w.index, w.subindex);
    const canopen::eds::Object* o = eds.find(w.index, w.subindex);
    if (!o) continue;  // the boot check names the missing object
    const std::uint8_t size = canopen::eds::data_type_size(o->data_type);
    if (w.size == 0) {
      if (size != 1 && size != 2 && size != 4) {
        refusals.push_back(std::string(head) + " '" + o->parameter_name + "' is " +
                           canopen::eds::data_type_name(o->data_type) +
                           ": give `size` (1, 2 or 4) or write an object of 1, 2 or 4 bytes");
        continue;
      }
      w.size = size;
    }
    if (w.size != size) continue;  // the boot check names the size mismatch
    if (!canopen::eds::data_type_holds(o->data_type, 0)) {
      refusals.push_back(std::string(head) + " '" + o->parameter_name + "' is " +
                         canopen::eds::data_type_name(o->data_type) +
                         ": a vendor write sends an integer");
    } else if (!canopen::eds::data_type_holds(o->data_type, w.value)) {
      refusals.push_back(std::string(head) + " '" + o->parameter_name + "': value " +
                         std::to_string(w.value) + " is outside " +
                         canopen::eds::data_type_name(o->data_type));
    }
  }
  return refusals;
}

std::vector<std::string> check_drive_eds(Config& c, const FileReader& read) {
  std::vector<std::string> refusals;
  for (const BusDrive& bd : c.bus_drives()) {
    const std::uint8_t node = bd.node_id;
    DriveFileConfig* d = nullptr;
    for (auto& f : c.drives) {
      if (f.node_id == node) d = &f;
    }
    if (!d || d->eds.empty()) continue;
    const std::string who =
        "node " + std::to_string(node) + " (axis " + c.axes[bd.axis].name + "): ";
    auto text = read(d->eds);
    if (!text) {
      refusals.push_back(who + "EDS: " + text.error().message);
      continue;
    }
    const canopen::eds::ParseResult parsed = canopen::eds::parse(text.value(), d->eds);
    if (!parsed.ok()) {
      refusals.push_back(who + "EDS: " + parsed.error->message());
      continue;
    }
    for (auto& r : resolve_vendor_writes(*d, parsed.eds, c.source)) refusals.push_back(r);
    for (auto& r : canopen::check_boot_against_eds(parsed.eds, drive_setup(c, bd))) {
      refusals.push_back(r + " (EDS " + d->eds + ")");
    }
  }
  return refusals;
}

}  // namespace gantry::daemon::config
