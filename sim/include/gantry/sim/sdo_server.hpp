#pragma once
// The SDO server of one simulated drive (CiA 301: expedited and segmented download, expedited and
// segmented upload), the counterpart of the master's SdoClient
// (drivers/canopen/include/gantry/canopen/sdo_client.hpp). Pure like the drive: a request in, the
// reply out. What a write means to the drive (its rules per object and the side effects of a stored
// value) stays with the drive, behind WriteTarget; what the dictionary judges alone (existence,
// access, size, range) is checked here.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/sim/object_dictionary.hpp"

namespace gantry::sim {

class SdoServer {
 public:
  // The device behind the server.
  class WriteTarget {
   public:
    // Object-specific write rules (PDO parameters, state-dependent objects): 0 or an abort code.
    virtual std::uint32_t validate_write(const Entry& entry, std::int64_t value) const = 0;
    // Stores a value written from the bus and runs its side effects.
    virtual void store(Entry& entry, std::int64_t value, std::int64_t now_ns,
                       can::FrameSink& out) = 0;

   protected:
    ~WriteTarget() = default;
  };

  // The dictionary and the target must outlive the server (the drive owns all three).
  SdoServer(std::uint8_t node_id, ObjectDictionary& od, WriteTarget& target)
      : node_id_(node_id), od_(od), target_(target) {}

  // One frame on 0x600 + node. The reply, or nullopt where none is due (no 8-byte request, or the
  // client's own abort). `injected_abort` non-zero answers every request with that abort code.
  std::optional<can::Frame> on_request(const can::Frame& req, std::uint32_t injected_abort,
                                       std::int64_t now_ns, can::FrameSink& out);

  // Forgets any transfer under way (NMT stop, boot).
  void abort_transfers();

 private:
  struct UploadTransfer {
    bool active = false;
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::string data;
    std::size_t offset = 0;
    bool toggle = false;
  };
  struct DownloadTransfer {
    bool active = false;
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::size_t size = 0;  // indicated by the client, 0 if not
    std::array<std::uint8_t, 8> data{};
    std::size_t received = 0;
    bool toggle = false;
  };

  can::Frame download(const can::Frame& req, std::int64_t now_ns, can::FrameSink& out);
  can::Frame download_segment(const can::Frame& req, std::int64_t now_ns, can::FrameSink& out);
  can::Frame commit(std::uint16_t index, std::uint8_t sub, std::size_t size, std::uint32_t raw,
                    std::int64_t now_ns, can::FrameSink& out);
  can::Frame upload(const can::Frame& req);
  can::Frame upload_segment(const can::Frame& req);
  can::Frame response(std::uint8_t command, std::uint16_t index, std::uint8_t sub) const;
  can::Frame abort_frame(std::uint16_t index, std::uint8_t sub, std::uint32_t code) const;

  std::uint8_t node_id_;
  ObjectDictionary& od_;
  WriteTarget& target_;
  UploadTransfer upload_;
  DownloadTransfer download_;
};

}  // namespace gantry::sim
