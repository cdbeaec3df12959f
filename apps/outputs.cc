#include "apps/outputs.h"

#include "apps/commands.h"

namespace mvcap {

void RefuseOutputOverInputs(const NamedPath& output, const std::vector<NamedPath>& inputs) {
  std::string error;
  if (!CheckOutputApartFromInputs(output, inputs, &error)) UsageError(error);
}

std::unique_ptr<StagedFolder> StageOutputFolder(const std::string& out) {
  std::string error;
  if (!MayReplaceFolder(out, &error)) UsageError(error);
  std::unique_ptr<StagedFolder> staged = StagedFolder::Begin(out, &error);
  if (!staged) throw CommandError{error};
  return staged;
}

void CommitOutput(StagedFolder& staged) {
  std::string error;
  if (!staged.Commit(&error)) throw CommandError{staged.InTermsOfTarget(error)};
}

void CommitOutput(StagedFiles& staged) {
  std::string error;
  if (!staged.Commit(&error)) throw CommandError{error};
}

}  // namespace mvcap
