# Generates prompt_text.hpp: the prompt templates as string constants (run by CMake at
# build time whenever a template changes).
file(READ ${BRAIN} brain)
file(READ ${CEREBELLUM} cerebellum)
file(WRITE ${OUTPUT} "// Generated from planning/prompts/*.txt; do not edit.\n#pragma once\nnamespace ahead::planning {\ninline constexpr const char* kBrainPromptTemplate = R\"AHEAD_PROMPT(${brain})AHEAD_PROMPT\";\ninline constexpr const char* kCerebellumPromptTemplate = R\"AHEAD_PROMPT(${cerebellum})AHEAD_PROMPT\";\n}  // namespace ahead::planning\n")
