#include "recording.hpp"

#include <arpa/inet.h>
#include <zlib.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "pom/memory/errors.hpp"

namespace pom::node {
namespace {

constexpr std::uint32_t kLcmMagic = 0xEDA1DA01u;
constexpr std::size_t kLcmEventHeader = 4 + 8 + 8 + 4 + 4;  // magic, eventnum, stamp, lengths
constexpr std::int32_t kLcmMaxChannel = 1000;               // LCM refuses longer channel names

std::int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::uint32_t be32(const unsigned char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return ntohl(v);
}

std::int64_t be64(const unsigned char* p) {
  return std::int64_t((std::uint64_t(be32(p)) << 32) | be32(p + 4));
}

struct EventDeleter {
  void operator()(lcm_eventlog_event_t* e) const {
    if (e) lcm_eventlog_free_event(e);
  }
};

}  // namespace

std::uint32_t sample_checksum(const std::uint8_t* bytes, std::size_t size) {
  return std::uint32_t(crc32_z(crc32_z(0, Z_NULL, 0), bytes, size));
}

std::string sample_channel(const TopicInfo& t, bool dispose) {
  return std::string(t.name) + "|" + t.type_name() + (dispose ? "|dispose" : "");
}

// ---------------------------------------------------------------------------------------------
RecordingWriter::RecordingWriter(const std::string& path,
                                 const std::vector<const TopicInfo*>& topics, nlohmann::json header)
    : path_(path) {
  log_ = lcm_eventlog_create(path.c_str(), "w");
  if (!log_) throw RecordingError(path + ": cannot create (" + std::strerror(errno) + ")");
  header["format"] = kRecordingFormat;
  header["version"] = kRecordingVersion;
  header["checksum"] = "crc32";
  header["created_ns"] = wall_ns();
  nlohmann::json list = nlohmann::json::array();
  for (const TopicInfo* t : topics) {
    list.push_back({{"topic", t->name},
                    {"type", t->type_name()},
                    {"type_hash", t->type_hash()},
                    {"qos", to_string(t->qos)}});
  }
  header["topics"] = list;
  const std::string text = header.dump();
  write_raw(kRecordingHeaderChannel, wall_ns() / 1000, text.data(), text.size());
}

RecordingWriter::~RecordingWriter() {
  try {
    close();
  } catch (...) {
  }
}

void RecordingWriter::write_raw(const std::string& channel, std::int64_t stamp_us, const void* data,
                                std::size_t size) {
  if (!log_) throw RecordingError(path_ + ": write after close");
  if (size > std::size_t(INT32_MAX)) {
    throw RecordingError(path_ + ": a " + std::to_string(size) +
                         "-byte sample does not fit an LCM event (2 GiB at most)");
  }
  lcm_eventlog_event_t e{};
  e.timestamp = stamp_us;
  e.channellen = std::int32_t(channel.size());
  e.datalen = std::int32_t(size);
  e.channel = const_cast<char*>(channel.c_str());
  e.data = const_cast<void*>(data);
  if (lcm_eventlog_write_event(log_, &e) != 0) {
    throw RecordingError(path_ + ": write failed at event " + std::to_string(e.eventnum) + " (" +
                         std::strerror(errno) + ")");
  }
}

void RecordingWriter::write(const TopicInfo& t, bool dispose, std::int64_t stamp_us,
                            const std::uint8_t* bytes, std::size_t size) {
  // The sample, then its CRC-32 (big-endian).
  std::vector<std::uint8_t> data(size + kChecksumBytes);
  if (size) std::memcpy(data.data(), bytes, size);
  const std::uint32_t crc = htonl(sample_checksum(bytes, size));
  std::memcpy(data.data() + size, &crc, kChecksumBytes);
  write_raw(sample_channel(t, dispose), stamp_us, data.data(), data.size());
  ++events_;
  ++counts_[t.name];
}

void RecordingWriter::flush() {
  if (log_ && std::fflush(log_->f) != 0) {
    throw RecordingError(path_ + ": flush failed (" + std::strerror(errno) + ")");
  }
}

void RecordingWriter::close() {
  if (!log_) return;
  nlohmann::json end = {{"events", events_}, {"counts", counts_}};
  const std::string text = end.dump();
  std::string error;
  try {
    write_raw(kRecordingEndChannel, wall_ns() / 1000, text.data(), text.size());
  } catch (const RecordingError& e) {
    error = e.what();
  }
  if (std::fflush(log_->f) != 0 && error.empty()) {
    error = path_ + ": flush failed (" + std::strerror(errno) + ")";
  }
  lcm_eventlog_destroy(log_);
  log_ = nullptr;
  if (!error.empty()) throw RecordingError(error);
}

// ---------------------------------------------------------------------------------------------
RecordingReader::RecordingReader(const std::string& path) : path_(path) {
  try {
    open();
  } catch (...) {
    // No destructor runs for a constructor that throws: close the file open() opened.
    if (log_) lcm_eventlog_destroy(log_);
    log_ = nullptr;
    throw;
  }
}

RecordingReader::~RecordingReader() {
  if (log_) lcm_eventlog_destroy(log_);
}

void RecordingReader::open() {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path_, ec);
  if (ec) throw RecordingError(path_ + ": cannot open (" + ec.message() + ")");
  size_ = std::int64_t(size);
  if (log_) lcm_eventlog_destroy(log_);
  log_ = lcm_eventlog_create(path_.c_str(), "r");
  if (!log_) throw RecordingError(path_ + ": cannot open (" + std::strerror(errno) + ")");
  last_event_ = -1;
  samples_ = 0;
  closed_ = ended_ = false;
  announced_ = -1;

  // The header event.
  unsigned char head[kLcmEventHeader];
  if (size_ < std::int64_t(kLcmEventHeader) ||
      std::fread(head, 1, kLcmEventHeader, log_->f) != kLcmEventHeader || be32(head) != kLcmMagic) {
    throw RecordingError(path_ + ": not an LCM event log (no event header at byte 0)");
  }
  std::fseek(log_->f, 0, SEEK_SET);
  std::unique_ptr<lcm_eventlog_event_t, EventDeleter> e(lcm_eventlog_read_next_event(log_));
  if (!e || e->eventnum != 0 ||
      std::string(e->channel, std::size_t(e->channellen)) != kRecordingHeaderChannel) {
    throw RecordingError(path_ + ": not a POM recording (event 0 is not on channel '" +
                         kRecordingHeaderChannel + "')");
  }
  try {
    header_ = nlohmann::json::parse(static_cast<const char*>(e->data),
                                    static_cast<const char*>(e->data) + e->datalen);
  } catch (const std::exception& ex) {
    throw RecordingError(path_ + ": the recording header is not JSON (" + ex.what() + ")");
  }
  // A header of the wrong shape ("format": [], a topic that is not an object) is refused, not
  // thrown out of the reader as a JSON type error.
  try {
    if (!header_.is_object() || header_.value("format", "") != kRecordingFormat) {
      throw RecordingError(path_ + ": the header's format is not '" + kRecordingFormat + "'");
    }
    if (!header_["version"].is_number_integer() ||
        header_["version"].get<int>() < kRecordingOldestVersion ||
        header_["version"].get<int>() > kRecordingVersion) {
      throw RecordingError(path_ + ": recording format version " + header_["version"].dump() +
                           ", this build reads versions " +
                           std::to_string(kRecordingOldestVersion) + " to " +
                           std::to_string(kRecordingVersion));
    }
    version_ = header_["version"].get<int>();
    if (version_ >= 2 && header_.value("checksum", std::string()) != "crc32") {
      throw RecordingError(path_ + ": the header's checksum is " + header_.value("checksum", "?") +
                           ", this build checks crc32");
    }
    // The types must be the ones this build was compiled with (same IDL), or the bytes would be
    // read as something else.
    if (header_.contains("topics") && header_["topics"].is_array()) {
      for (const auto& t : header_["topics"]) {
        const std::string name = t.value("topic", std::string());
        const TopicInfo* info = nullptr;
        try {
          info = &find_topic(name);
        } catch (const InputError& e) {
          throw RecordingError(path_ + ": header: " + e.what());
        }
        const std::string hash = t.value("type_hash", std::string());
        if (t.value("type", std::string()) != info->type_name() ||
            (!hash.empty() && !info->type_hash().empty() && hash != info->type_hash())) {
          throw RecordingError(path_ + ": " + name + " was recorded with another definition of " +
                               t.value("type", std::string("?")) + " (type hash " + hash +
                               ", this build's " + info->type_name() + " is " + info->type_hash() +
                               "): the IDL changed since");
        }
      }
    }
  } catch (const nlohmann::json::exception& ex) {
    throw RecordingError(path_ + ": the recording header is malformed (" + ex.what() + ")");
  }
  last_event_ = 0;
}

void RecordingReader::rewind() { open(); }

bool RecordingReader::next(RecordedEvent& out) {
  for (;;) {
    if (ended_) return false;
    const std::int64_t at = ftello(log_->f);
    if (at == size_) {  // the end of a file that was not closed: complete events only
      ended_ = true;
      return false;
    }
    const std::string where = path_ + ": event " + std::to_string(last_event_ + 1) + " at byte " +
                              std::to_string(at) + ": ";
    // Check the event header before LCM reads it: LCM would skip garbage to the next sync word
    // (silently losing events) and trust the lengths.
    unsigned char head[kLcmEventHeader];
    if (size_ - at < std::int64_t(kLcmEventHeader) ||
        std::fread(head, 1, kLcmEventHeader, log_->f) != kLcmEventHeader) {
      throw RecordingError(where + "truncated (" + std::to_string(size_ - at) +
                           " bytes left, an event header is " + std::to_string(kLcmEventHeader) +
                           ")");
    }
    const std::int64_t eventnum = be64(head + 4);
    const std::int32_t channellen = std::int32_t(be32(head + 20));
    const std::int32_t datalen = std::int32_t(be32(head + 24));
    if (be32(head) != kLcmMagic) throw RecordingError(where + "corrupt (no LCM sync word)");
    if (eventnum != last_event_ + 1) {
      throw RecordingError(where + "corrupt (event number " + std::to_string(eventnum) +
                           ", expected " + std::to_string(last_event_ + 1) + ")");
    }
    if (channellen <= 0 || channellen >= kLcmMaxChannel || datalen < 0) {
      throw RecordingError(where + "corrupt (channel length " + std::to_string(channellen) +
                           ", data length " + std::to_string(datalen) + ")");
    }
    const std::int64_t end = at + std::int64_t(kLcmEventHeader) + channellen + datalen;
    if (end > size_) {
      throw RecordingError(where + "truncated (the event needs " + std::to_string(end - at) +
                           " bytes, " + std::to_string(size_ - at) + " are left)");
    }
    fseeko(log_->f, at, SEEK_SET);
    std::unique_ptr<lcm_eventlog_event_t, EventDeleter> e(lcm_eventlog_read_next_event(log_));
    if (!e || e->eventnum != eventnum) {
      // LCM checks that the next event starts with a sync word: say where the damage is.
      unsigned char next[4];
      fseeko(log_->f, end, SEEK_SET);
      if (end < size_ &&
          (size_ - end < 4 || std::fread(next, 1, 4, log_->f) != 4 || be32(next) != kLcmMagic)) {
        throw RecordingError(path_ + ": event " + std::to_string(eventnum + 1) + " at byte " +
                             std::to_string(end) + ": corrupt (no LCM sync word)");
      }
      throw RecordingError(where + "corrupt (the LCM reader refused it)");
    }
    last_event_ = eventnum;
    const std::string channel(e->channel, std::size_t(e->channellen));
    if (channel == kRecordingEndChannel) {
      try {
        const auto j = nlohmann::json::parse(static_cast<const char*>(e->data),
                                             static_cast<const char*>(e->data) + e->datalen);
        announced_ = j.at("events").get<std::int64_t>();
      } catch (const std::exception& ex) {
        throw RecordingError(where + "the end event is not valid JSON (" + ex.what() + ")");
      }
      if (announced_ != samples_) {
        throw RecordingError(where + "the end event announces " + std::to_string(announced_) +
                             " samples, the file holds " + std::to_string(samples_));
      }
      closed_ = ended_ = true;
      return false;
    }
    // "<topic>|<type>[|dispose]"
    const auto bar = channel.find('|');
    if (bar == std::string::npos) {
      throw RecordingError(where + "channel '" + channel + "' is not <topic>|<type>");
    }
    const std::string topic = channel.substr(0, bar);
    std::string type = channel.substr(bar + 1);
    bool dispose = false;
    if (const auto bar2 = type.find('|'); bar2 != std::string::npos) {
      if (type.substr(bar2 + 1) != "dispose") {
        throw RecordingError(where + "channel '" + channel + "': unknown suffix");
      }
      dispose = true;
      type.resize(bar2);
    }
    const TopicInfo* t = nullptr;
    try {
      t = &find_topic(topic);
    } catch (const InputError& ex) {
      throw RecordingError(where + ex.what());
    }
    if (type != t->type_name()) {
      throw RecordingError(where + "topic " + topic + " was recorded with type " + type +
                           ", this build's type is " + t->type_name());
    }
    out.event = eventnum;
    out.offset = at;
    out.stamp_us = e->timestamp;
    out.topic = t;
    out.dispose = dispose;
    const auto* data = static_cast<const std::uint8_t*>(e->data);
    std::size_t size = std::size_t(e->datalen);
    out.damage.clear();
    if (has_checksums()) {
      if (size < kChecksumBytes) {
        throw RecordingError(where + "corrupt (" + std::to_string(size) +
                             " data bytes, fewer than the checksum)");
      }
      size -= kChecksumBytes;
      std::uint32_t recorded;
      std::memcpy(&recorded, data + size, kChecksumBytes);
      recorded = ntohl(recorded);
      const std::uint32_t actual = sample_checksum(data, size);
      if (recorded != actual) {
        char text[96];
        std::snprintf(text, sizeof text, "checksum %08x recorded, the %zu bytes give %08x",
                      recorded, size, actual);
        out.damage = text;
      }
    }
    out.bytes.assign(data, data + size);
    ++samples_;
    return true;
  }
}

}  // namespace pom::node
