#pragma once
// FMLOC_API marks what libfmloc exports. The library is built with -fvisibility=hidden, so a name
// that a public header does not declare with it stays inside (scripts/check-exports.py checks it).
#define FMLOC_API __attribute__((visibility("default")))
