// qemuArgv (fsmc/pil/qemu.hpp).
#include "fsmc/pil/qemu.hpp"

namespace fsmc::pil {

std::vector<std::string> qemuArgv(const QemuOptions& o) {
    std::vector<std::string> argv = {o.program,
                                     "-M", o.machine,
                                     "-nographic",
                                     "-monitor", "none",
                                     "-no-reboot",
                                     "-kernel", o.image.string(),
                                     "-semihosting-config", "enable=on,target=native",
                                     "-chardev", "socket,id=slcan,path=" + o.socketPath.string() + ",server=on,wait=off,mux=on",
                                     "-serial", "chardev:slcan"};
    if (o.icountShift) {
        argv.emplace_back("-icount");
        argv.emplace_back("shift=" + std::to_string(*o.icountShift));
    }
    return argv;
}

}  // namespace fsmc::pil
