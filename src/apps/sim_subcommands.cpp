// The `locoman sim` subcommands other than `walk` register here.
#include "apps/commands.hpp"

namespace locoman::apps {

void addSimSubcommands(CLI::App& /*sim*/, Job& /*job*/) {}

}  // namespace locoman::apps
