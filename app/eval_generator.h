// `anyrig eval generator` (app/cmd_eval_generator.cc), dispatched by `anyrig eval`.
#pragma once

#include <string>
#include <vector>

namespace anyrig::app {
int RunEvalGenerator(const std::vector<std::string>& args);
}
