#pragma once
// POM recordings: timestamped DDS samples in an LCM event log (overview: nodes/record/README.md).
//
// Format (version 2). A standard LCM event log (lcm_eventlog_*: big-endian event headers with
// the 0xEDA1DA01 sync word, an event number counting from 0 and a timestamp in microseconds
// since the Unix epoch), whose events are:
//
//  - event 0, channel "pom/recording": a JSON header, e.g.
//      {"format": "pom.recording", "version": 2, "checksum": "crc32",
//       "created_ns": 1718000000000000000, "source": "record" | "import",
//       "dataset": "/path" (import only),
//       "topics": [{"topic": "pom/frame", "type": "pom_msgs::Frame", "qos": "stream"}, ...]}
//  - one event per sample, channel "<topic>|<type>", e.g. "pom/frame|pom_msgs::Frame"; the data
//    is the sample exactly as Cyclone serializes it: the 4-byte encapsulation header (CDR or
//    XCDR2, little or big endian) followed by the CDR stream (what dds_takecdr gives and
//    dds_writecdr takes), then 4 bytes: the CRC-32 (zlib's, big-endian) of those sample bytes.
//    The timestamp is when the recorder took the sample (CLOCK_REALTIME; monotone in the
//    file), or the frame's stamp for an imported dataset.
//  - a disposal of an instance of a keyed topic (pom/object), channel "<topic>|<type>|dispose":
//    the data is the serialized key, then its CRC-32.
//
// Version 1 is the same without the checksums (no "checksum" key, the data is the sample
// alone): it is still read, and a reader says it cannot check it.
//  - a last event, channel "pom/recording/end", written when the recorder closes the file:
//      {"events": N, "counts": {"pom/frame": 74, ...}}
//    N counts the sample events. A file without it was not closed (the recorder was killed, or
//    the file is truncated); its complete events are still readable.
//
// Channels keep the LCM tools useful (lcm-logplayer, lcm-spy list the topics by name) and put
// the type next to the topic so that a recording is self-describing; the payload stays the
// untouched CDR so that a replay is byte-exact.

#include <lcm/eventlog.h>

#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "topic_registry.hpp"

namespace pom::node {

//! A recording that cannot be read (not an LCM log, not a POM recording, truncated, corrupt).
//! The message names the file, the event number and the byte offset.
class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr const char* kRecordingHeaderChannel = "pom/recording";
constexpr const char* kRecordingEndChannel = "pom/recording/end";
constexpr const char* kRecordingFormat = "pom.recording";
constexpr int kRecordingVersion = 2;        //!< what RecordingWriter writes
constexpr int kRecordingOldestVersion = 1;  //!< the oldest RecordingReader reads (no checksums)
constexpr std::size_t kChecksumBytes = 4;   //!< the CRC-32 after each sample (version 2)

//! CRC-32 (zlib's) of `size` bytes.
std::uint32_t sample_checksum(const std::uint8_t* bytes, std::size_t size);

//! "<topic>|<type>" or "<topic>|<type>|dispose".
std::string sample_channel(const TopicInfo& t, bool dispose);

struct RecordedEvent {
  std::int64_t event = -1;    //!< LCM event number (0 is the header)
  std::int64_t offset = 0;    //!< byte offset of the event in the file
  std::int64_t stamp_us = 0;  //!< microseconds since the epoch
  const TopicInfo* topic = nullptr;
  bool dispose = false;
  std::vector<std::uint8_t> bytes;  //!< encapsulation header + CDR (without the checksum)
  //! Empty when the bytes match their checksum (or the file has none, version 1); else what
  //! is wrong ("checksum 1a2b3c4d recorded, the bytes give 5e6f7a8b"). Such a sample must not
  //! be published.
  std::string damage;
  bool intact() const { return damage.empty(); }
};

class RecordingWriter {
 public:
  //! Creates (truncates) `path` and writes the header; `header` gets format, version,
  //! created_ns and topics added. Throws RecordingError when the file cannot be created.
  RecordingWriter(const std::string& path, const std::vector<const TopicInfo*>& topics,
                  nlohmann::json header);
  //! Closes the file (with the end event) if close() was not called; never throws.
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  //! Appends one sample (or disposal). Throws RecordingError on a write error (disk full).
  void write(const TopicInfo& t, bool dispose, std::int64_t stamp_us, const std::uint8_t* bytes,
             std::size_t size);
  //! Pushes buffered events to the file (a killed recorder loses at most what came after).
  void flush();
  //! Writes the end event and closes the file. Throws RecordingError on a write error.
  void close();

  std::int64_t events() const { return events_; }
  const std::map<std::string, std::int64_t>& counts() const { return counts_; }
  const std::string& path() const { return path_; }

 private:
  void write_raw(const std::string& channel, std::int64_t stamp_us, const void* data,
                 std::size_t size);
  std::string path_;
  lcm_eventlog_t* log_ = nullptr;
  std::int64_t events_ = 0;
  std::map<std::string, std::int64_t> counts_;
};

class RecordingReader {
 public:
  //! Opens `path` and reads its header. Throws RecordingError when the file is missing, not an
  //! LCM event log, or its first event is not a POM recording header of a known version.
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const nlohmann::json& header() const { return header_; }
  //! The next sample event; false at the end (the end event, or the end of a file that was not
  //! closed). Throws RecordingError on a truncated or corrupt event, a gap in the event
  //! numbers (the LCM reader skipped garbage), or an unknown topic or a type that differs from
  //! this build's. A sample whose bytes do not match their checksum is returned with
  //! `damage` set (the caller names it and refuses it; the events after it are still read).
  bool next(RecordedEvent& e);
  //! The format version of the file (1 or 2).
  int version() const { return version_; }
  //! Samples carry checksums (version 2).
  bool has_checksums() const { return version_ >= 2; }
  //! True once the end event was read (the recorder closed the file).
  bool closed_cleanly() const { return closed_; }
  //! The sample count the end event announced (-1 before it is read).
  std::int64_t announced_events() const { return announced_; }
  //! Back to the first sample (for --loop).
  void rewind();
  const std::string& path() const { return path_; }

 private:
  void open();
  std::string path_;
  lcm_eventlog_t* log_ = nullptr;
  std::int64_t size_ = 0;
  std::int64_t last_event_ = -1;
  std::int64_t samples_ = 0;
  std::int64_t announced_ = -1;
  bool closed_ = false, ended_ = false;
  int version_ = kRecordingVersion;
  nlohmann::json header_;
};

}  // namespace pom::node
