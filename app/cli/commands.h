#pragma once
// The CLI's subcommands. Each returns the process exit code (0 ok, 1 failure) and throws
// UsageError for bad usage (exit 2); reef::Error is caught by main and printed on one line.

namespace reef::cli {

int cmdNew(int argc, char** argv);
int cmdInfo(int argc, char** argv);
int cmdSynth(int argc, char** argv);
int cmdDemo(int argc, char** argv);
int cmdTrack(int argc, char** argv);
int cmdImport(int argc, char** argv);
int cmdCombine(int argc, char** argv);
int cmdLinkage(int argc, char** argv);
int cmdCluster(int argc, char** argv);
int cmdDescribe(int argc, char** argv);
int cmdEmbed(int argc, char** argv);
int cmdWeights(int argc, char** argv);
int cmdExport(int argc, char** argv);
int cmdSimulate(int argc, char** argv);
int cmdSynthProject(int argc, char** argv);
int cmdEval(int argc, char** argv);
int cmdTrain(int argc, char** argv);
int cmdExemplar(int argc, char** argv);
int cmdHeatmap(int argc, char** argv);
int cmdPack(int argc, char** argv);
int cmdSteer(int argc, char** argv);

}  // namespace reef::cli
