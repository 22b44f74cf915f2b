#pragma once
// Does a drive, as its EDS describes it, accept the boot this master will run on it? Every step
// of NodeBoot::plan(setup) is held against the object it names: it must exist, be readable for a
// read and writable for a write, and have a data type of the step's size (and the value within
// LowLimit..HighLimit where the EDS gives them). Every PDO mapping entry the boot writes must
// name an object that exists, is PDO-mappable, has the mapped length and the direction of its
// PDO; the mapping objects must hold as many entries as the boot maps. Pure, and every refusal
// is one line naming the node, the object and the reason.

#include <string>
#include <vector>

#include "gantry/canopen/eds.hpp"
#include "gantry/canopen/node_boot.hpp"

namespace gantry::canopen {

// The objects a CSP drive of this master must have, whatever its boot writes.
inline constexpr std::uint16_t kRequiredObjects[] = {0x1016, 0x1017, 0x6040, 0x6041, 0x6060,
                                                     0x6061, 0x6064, 0x607A, 0x60C2};

// Empty when the drive accepts the boot; else every refusal, e.g. "node 2: 0x607A:00 'Target
// position' is ro in the EDS, the boot maps it into RPDO1 (needs rw, wo or rww)".
std::vector<std::string> check_boot_against_eds(const eds::Eds& eds, const DriveSetup& setup);

// The size in bytes an SDO write to index:sub has by the EDS, 0 if the object is absent or of
// variable length (a vendor write without `size` takes it from here).
std::uint8_t eds_object_size(const eds::Eds& eds, std::uint16_t index, std::uint8_t subindex);

}  // namespace gantry::canopen
