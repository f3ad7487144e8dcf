#pragma once
// pom_replay FILE: publishes a recording (nodes/record/recording.hpp) again, byte for byte.

#include "node.hpp"

namespace pom::node {

constexpr const char* kRecordingReplayUsage =
    "usage: pom_replay FILE [--rate R | --lossless] [--loop] [--topics T1,T2,...]\n"
    "                  [--pace-on reid|relations] [--window N] [--readers N] [--timeout S]\n"
    "                  [--resend-after S] [--report FILE] [--check] [--domain N]\n"
    "  Publishes the samples of a recording (pom_record) again, the same serialized bytes.\n"
    "  --rate R: at the recorded pace scaled by R (1 = as recorded, 2 = twice as fast).\n"
    "  --lossless (default, or --rate 0): in file order as fast as the pipeline acknowledges\n"
    "  the frames: frame t + window is published once the --pace-on role acked frame t; a frame\n"
    "  not acked after --resend-after S (default 2, 0 = never) is published again (a restarted\n"
    "  node missed it; the owner applies a resent update once). --topics publishes only those\n"
    "  topics of the file. --readers N: matched readers to wait for on every topic before the\n"
    "  first sample (default: 3 on pom/frame, none elsewhere). --loop starts over at the end\n"
    "  (the same bytes: frame ids repeat). --check reads and validates the whole file and\n"
    "  publishes nothing. Exit: 0 done, 2 usage, 3 frames left unacked, 4 bad recording.\n";

//! Runs the recording replay: parses argv (FILE and the options above) and publishes.
int replay_recording(int argc, char** argv);

}  // namespace pom::node
