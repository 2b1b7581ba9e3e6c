// The library's only way to speak: a sink the application installs.
#pragma once

#include <functional>
#include <string>

namespace envrecon {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

using LogSink = std::function<void(LogLevel, const std::string&)>;

// Installs the process-wide sink (the app does this once); an empty sink silences the library.
void SetLogSink(LogSink sink);
void Log(LogLevel level, const std::string& message);

// Progress of a long step: done out of total, with a short label. Library
// functions take one of these; the app decides how to show it.
using ProgressFn = std::function<void(const std::string& label, long done, long total)>;

}  // namespace envrecon
