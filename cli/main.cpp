// motionpred: forecasts human motion with a convmotion weights file.
#include <csignal>
#include <cstdio>
#include <iostream>
#include <new>
#include <string>

#include "cli.hpp"
#include "convmotion/convmotion.hpp"
#include "kernels/packed_gemm.hpp"

int main(int argc, char** argv) {
  // A reader that closes a pipe or FIFO early makes write() fail with EPIPE, which the
  // writers report and clean up after, instead of killing the process mid-way.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"motionpred: forecast human motion with a ConvSeq2Seq model (format-v1 weights)"};
  app.require_subcommand(1);
  // The GEMM body is named because figures (and bug reports) differ between CPUs.
  app.set_version_flag("--version",
                       std::string("motionpred ") + CONVMOTION_VERSION + " (GEMM: " +
                           convmotion::kernels::gemm_kernel_name(convmotion::kernels::active_gemm_kernel()) + ")");
  std::vector<std::pair<CLI::App*, motionpred::Run>> commands;
  auto add = [&](motionpred::Run (*adder)(CLI::App&)) {
    const size_t before = app.get_subcommands({}).size();
    motionpred::Run run = adder(app);
    commands.emplace_back(app.get_subcommands({})[before], std::move(run));
  };
  add(motionpred::add_predict);
  add(motionpred::add_info);
  add(motionpred::add_bench);
  add(motionpred::add_eval);
  add(motionpred::add_render);
  add(motionpred::add_convert);

  // CLI11 would only say that a subcommand is required; name the word it did not know.
  if (argc > 1 && argv[1][0] != '-') {
    std::string known;
    bool found = false;
    for (const auto& [sub, run] : commands) {
      found = found || sub->get_name() == argv[1];
      known += (known.empty() ? "" : ", ") + sub->get_name();
    }
    if (!found) {
      std::cerr << "motionpred: unknown command '" << argv[1] << "' (commands: " << known
                << "; see motionpred --help)\n";
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string what = e.what();
    for (char& c : what)
      if (c == '\n') c = ' ';
    std::cerr << "motionpred: " << what << " (see motionpred --help)\n";
    return 2;
  }
  try {
    for (auto& [sub, run] : commands)
      if (sub->parsed()) run();
  } catch (const std::bad_alloc&) {
    std::cerr << "motionpred: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "motionpred: " << e.what() << "\n";
    return 1;
  }
  // A table or JSON line that did not reach stdout (a full disk, a closed pipe) is a failure.
  std::cout.flush();
  if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout)) {
    std::cerr << "motionpred: stdout: write failed\n";
    return 1;
  }
  return 0;
}
