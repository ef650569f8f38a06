// `anyrig eval generator` (app/cmd_eval_generator.cc), `anyrig eval rigs` (app/cmd_eval_rigs.cc)
// and `anyrig eval prompts` (app/cmd_eval_prompts.cc), dispatched by `anyrig eval`.
#pragma once

#include <string>
#include <vector>

namespace anyrig::app {
int RunEvalGenerator(const std::vector<std::string>& args);
int RunEvalRigs(const std::vector<std::string>& args);
int RunEvalPrompts(const std::vector<std::string>& args);
}
