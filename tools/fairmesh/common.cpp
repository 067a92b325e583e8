#include "common.hpp"

#include <exception>
#include <iostream>
#include <new>

#include "fairmesh/error.hpp"

namespace fairmesh::cli {

int guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const InvalidArgument& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_usage;
  } catch (const InputError& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_input;
  } catch (const OutputError& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_output;
  } catch (const Cancelled&) {
    std::cerr << "fairmesh: cancelled\n";
    return exit_cancelled;
  } catch (const ProcessingError& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_processing;
  } catch (const Error& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_processing;
  } catch (const std::bad_alloc&) {
    std::cerr << "fairmesh: error: out of memory\n";
    return exit_processing;
  } catch (const std::exception& e) {
    std::cerr << "fairmesh: internal error: " << e.what() << "\n";
    return exit_processing;
  }
}

void log_line(const GlobalFlags& flags, const std::string& line) {
  if (!flags.quiet) std::cerr << line << "\n";
}

}  // namespace fairmesh::cli
