#pragma once
// pom_replay FILE: publishes a recording (nodes/record/recording.hpp) again, byte for byte.

#include "node.hpp"

namespace pom::node {

constexpr const char* kRecordingReplayUsage =
    "usage: pom_replay FILE [--rate R | --lossless] [--loop | --laps N] [--topics T1,T2,...]\n"
    "                  [--pace-on reid|relations] [--window N] [--readers N] [--timeout S]\n"
    "                  [--resend-after S] [--claim-ms MS] [--report FILE] [--check] [--domain N]\n"
    "                  [--stats-every S]\n"
    "  Publishes the samples of a recording (pom_record) again, the same serialized bytes.\n"
    "  --rate R: at the recorded pace scaled by R (1 = as recorded, 2 = twice as fast).\n"
    "  --lossless (default, or --rate 0): in file order as fast as the pipeline acknowledges\n"
    "  the frames: frame t + window is published once the --pace-on role acked frame t (or\n"
    "  refused it: rejected frames are counted and reported, never resent); a frame not acked\n"
    "  after --resend-after S (default 2, 0 = never) is published again (a restarted node\n"
    "  missed it; the owner applies a resent update once). --topics publishes only those\n"
    "  topics of the file. --readers N: matched readers to wait for on every topic before the\n"
    "  first sample (default: 3 on pom/frame, none elsewhere). --laps N goes through the file N\n"
    "  times, --loop until stopped (the same bytes: frame ids repeat, and the memory does not\n"
    "  change after the first lap). One replay per domain: a replay that finds another one\n"
    "  (pom/source, within --claim-ms, default 1000) refuses to start and names it. A sample\n"
    "  whose checksum fails is never published (counted). --check reads and validates the\n"
    "  whole file (every checksum, every sample's CDR) and publishes nothing. --stats-every S\n"
    "  prints the frames acked and their latency over the last S seconds, every S seconds.\n"
    "  Exit: 0 done, 2 usage, 3 frames left unacked, 4 bad recording (or samples refused for a\n"
    "  bad checksum), 5 another replay holds the domain.\n";

//! Runs the recording replay: parses argv (FILE and the options above) and publishes.
int replay_recording(int argc, char** argv);

}  // namespace pom::node
