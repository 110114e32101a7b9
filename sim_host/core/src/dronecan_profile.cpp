#include "fsmc/sim/dronecan_profile.hpp"

#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/math/quaternion.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace fsmc::sim {

namespace {

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument("config: " + msg); }

std::string percent(double share) { return std::to_string(static_cast<int>(std::lround(share * 100))) + " %"; }

}  // namespace

node::NodeIdentity hostIdentity(std::uint8_t nodeId) noexcept {
    node::NodeIdentity id;
    // A host node's unique ID: "fsmc-sim" and its node ID (a board reports its 96-bit UID).
    constexpr std::string_view tag = "fsmc-sim";
    for (std::size_t i = 0; i < tag.size(); ++i) id.uniqueId[i] = static_cast<std::uint8_t>(tag[i]);
    id.uniqueId[15] = nodeId;
    return id;
}

// ---- a wire shared by the vehicle's nodes -----------------------------------------------------
hal::CanBus& SharedBus::addPort() {
    ports_.push_back(std::make_unique<Port>(*this));
    return *ports_.back();
}

void SharedBus::pump() noexcept {
    hal::CanFrame f{};
    while (wire_.receive(f) == hal::IoResult::Done) {
        for (auto& p : ports_) p->queue_.push_back(f);
    }
}

hal::IoResult SharedBus::sendFrom(Port& from, const hal::CanFrame& f, const std::uint64_t* deadlineUs) noexcept {
    const hal::IoResult r = deadlineUs != nullptr ? wire_.sendBy(f, *deadlineUs) : wire_.send(f);
    if (r == hal::IoResult::Done) {
        ++from.counters_.txFrames;
        // The other controllers on the wire hear it.
        for (auto& p : ports_) {
            if (p.get() != &from) p->queue_.push_back(f);
        }
    } else if (r == hal::IoResult::WouldBlock) {
        ++from.counters_.txWouldBlock;
    } else {
        ++from.counters_.txErrors;
    }
    return r;
}

hal::IoResult SharedBus::Port::receive(hal::CanFrame& f) noexcept {
    owner_.pump();
    if (queue_.empty()) return hal::IoResult::WouldBlock;
    f = queue_.front();
    queue_.pop_front();
    ++counters_.rxFrames;
    return hal::IoResult::Done;
}

const hal::BusCounters& SharedBus::Port::counters() const noexcept {
    // The wire's controller state is every port's (one transceiver's view of the bus).
    const hal::BusCounters& w = owner_.wire_.counters();
    counters_.errorState = w.errorState;
    counters_.txErrorCount = w.txErrorCount;
    counters_.rxErrorCount = w.rxErrorCount;
    counters_.busOffEntries = w.busOffEntries;
    return counters_;
}

// ---- a simulated node --------------------------------------------------------------------------
SimNode::SimNode(std::string_view name, std::uint8_t configuredId, bool dynamic, hal::CanBus& bus1, hal::CanBus* bus2,
                 std::span<const dronecan::KnownType> types)
    : name_(name), identity_(hostIdentity(configuredId)), bus1_(&bus1), bus2_(bus2), types_(types) {
    identity_.name = name_;
    report_.name = name_;
    report_.uniqueId = identity_.uniqueId;
    report_.preferredId = configuredId;
    report_.dynamic = dynamic;
    const std::uint8_t id = dynamic ? 0 : configuredId;
    io_.emplace(*bus1_, bus2_, id, types_);
    report_.nodeId = id;
    // The configured ID is the preferred one; the PRNG's seed from it (distinct nodes, a reproducible run).
    if (dynamic) dna_.emplace(identity_.uniqueId, configuredId, 0x5EED0000u + configuredId);
}

void SimNode::setNodeId(std::uint8_t id, std::uint64_t nowUs) {
    io_->setNodeId(id);
    report_.nodeId = id;
    report_.allocatedAtS = static_cast<double>(nowUs) * 1e-6;
    nextStatusUs_ = nowUs + 1'000'000;
}

void SimNode::onAllocation(const dronecan::RxTransfer& t, std::uint64_t nowUs) {
    if (!dna_ || hasId()) return;  // a node with an ID takes no Allocation
    dna_->handle(t, nowUs);
    if (const auto id = dna_->allocated()) setNodeId(*id, nowUs);
}

dronecan::NodeStatus SimNode::status(std::uint64_t nowUs) const noexcept {
    dronecan::NodeStatus st{};
    st.uptime_sec = static_cast<std::uint32_t>(nowUs / 1'000'000u);
    st.health = dronecan::NodeStatus::kHealthOk;
    st.mode = dronecan::NodeStatus::kModeOperational;
    return st;
}

void SimNode::service(std::uint64_t nowUs) {
    if (dna_ && !hasId()) {
        if (silent_) return;  // a silent node's requests are not sent either
        dna_->poll(*io_, nowUs);
        report_.requests = dna_->counters().requests + dna_->counters().followups;
        return;
    }
    if (!hasId() || nowUs < nextStatusUs_) return;
    nextStatusUs_ += 1'000'000;
    if (publish(status(nowUs), 16, nowUs)) ++report_.nodeStatus;
}

void SimNode::answerNodeInfo(const dronecan::RxTransfer& t, std::uint64_t nowUs) {
    if (!canSend()) {
        ++report_.silenced;
        return;
    }
    dronecan::GetNodeInfo::Response r{};
    r.status = status(nowUs);
    r.software_version.major = 0;
    r.software_version.minor = 1;
    r.hardware_version.unique_id = identity_.uniqueId;
    (void)dronecan::assignText(r.name, name_);
    if (io_->respond<dronecan::GetNodeInfo>(t, r)) {
        ++report_.nodeInfo;
        ++report_.transfers;
    }
}

// ---- the vehicle -------------------------------------------------------------------------------
namespace {
hal::CanBus& portOf(SharedBus& b) { return b.addPort(); }
hal::CanBus* portOf(std::optional<SharedBus>& b) { return b ? &b->addPort() : nullptr; }
}  // namespace

DronecanVehicleIo::DronecanVehicleIo(hal::CanBus& bus, const SilConfig& cfg) : DronecanVehicleIo(bus, nullptr, cfg) {}

DronecanVehicleIo::~DronecanVehicleIo() = default;

DronecanVehicleIo::DronecanVehicleIo(hal::CanBus& bus, hal::CanBus* bus2, const SilConfig& cfg)
    : cfg_(cfg),
      share1_(bus),
      share2_(bus2 != nullptr ? std::optional<SharedBus>(std::in_place, *bus2) : std::nullopt),
      ahrs_("org.fsmc.sim.ahrs", cfg.vehicleDronecan.nodeId, cfg.vehicleDronecan.dynamicIds, portOf(share1_),
            portOf(share2_), kAhrsTypes),
      escNode_("org.fsmc.sim.esc", cfg.vehicleDronecan.escNodeId, cfg.vehicleDronecan.dynamicIds, portOf(share1_),
               portOf(share2_), kEscTypes),
      dt_(cfg.dt()),
      pitchLimit_(cfg.controller().pitchLimit),
      actuatorIds_(cfg.fc.dronecan.actuatorIds),
      servoIds_(cfg.fc.dronecan.servoIds),
      momentLimits_(node::momentLimitsInForce(cfg.fc)),
      divider_(node::ticksPerFrame(cfg.dt(), cfg.vehicleDronecan.ahrsHz > 0 ? cfg.vehicleDronecan.ahrsHz : 1.0 / cfg.dt())),
      escDivider_(cfg.vehicleDronecan.escStatusHz > 0 ? node::ticksPerFrame(cfg.dt(), cfg.vehicleDronecan.escStatusHz) : 0),
      safetyOff_(!cfg.vehicleDronecan.escWaitSafety) {
    if (cfg.vehicleDronecan.timeMasterNodeId != 0) {
        time_.emplace("org.fsmc.sim.time", cfg.vehicleDronecan.timeMasterNodeId, false, portOf(share1_),
                      portOf(share2_), kTimeTypes);
    }
}

std::uint64_t DronecanVehicleIo::micros(std::int64_t k) const noexcept {
    return startUs_ + static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * dt_ * 1e6));
}

void DronecanVehicleIo::setSilence(std::int64_t k) noexcept {
    const NodeSilence& s = cfg_.faults.nodeSilence;
    ahrs_.setSilent(s.silentAt(SilentNode::Ahrs, k, dt_));
    escNode_.setSilent(s.silentAt(SilentNode::Esc, k, dt_));
}

void DronecanVehicleIo::serviceTimeMaster(std::uint64_t now) {
    if (!time_) return;
    time_->service(now);
    if (now < nextSyncUs_) return;
    nextSyncUs_ += 1'000'000;
    // The master rule (Specification, 6. Application level functions, "Time synchronization"): each
    // message carries the time the previous one was transmitted, 0 in the first and when that was
    // more than MAX_BROADCASTING_PERIOD_MS (1.1 s) ago or was not transmitted; the in-process bus
    // transmits at once (on both interfaces alike), so the transmission time is the master's clock
    // at the send.
    const std::uint64_t masterUs = now + static_cast<std::uint64_t>(cfg_.vehicleDronecan.timeMasterOffsetUs);
    if (previousSyncUs_ && masterUs - *previousSyncUs_ > dronecan::GlobalTimeSync::kMaxBroadcastingPeriodMs * 1000u) {
        previousSyncUs_.reset();
    }
    dronecan::GlobalTimeSync m{};
    m.previous_transmission_timestamp_usec = previousSyncUs_.value_or(0);
    if (time_->publish(m, 1, now)) {
        previousSyncUs_ = masterUs;
    } else {
        previousSyncUs_.reset();  // not transmitted: the next one carries 0
    }
}

void DronecanVehicleIo::preflight(std::uint64_t nowUs) {
    auto none = [](const dronecan::RxTransfer&) {};
    auto noFrame = [](const hal::CanFrame&, const dronecan::RxResult&) {};
    ahrs_.poll(nowUs, none, noFrame);
    // The ESC node hears the FC's SafetyState and ArmingStatus before the flight too (no command
    // comes yet: the FC does not tick before it has a sample).
    escNode_.poll(nowUs, [&](const dronecan::RxTransfer& t) { (void)takeSafety(t, nullptr); }, noFrame);
    if (time_) time_->poll(nowUs, none, noFrame);
    ahrs_.service(nowUs);
    escNode_.service(nowUs);
    serviceTimeMaster(nowUs);
}

unsigned DronecanVehicleIo::publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) {
    // ahrs.Solution of step k (every divider_ steps), each node's NodeStatus once a second.
    const std::uint64_t now = micros(k);
    setSilence(k);
    unsigned failures = 0;
    if (divider_ != 0 && k % static_cast<std::int64_t>(divider_) == 0 && ahrs_.hasId()) {
        const auto q = math::quaternionFromEuler<double>({euler(0), euler(1), euler(2)});
        dronecan::AhrsSolution s{};
        s.timestamp.usec = now;
        s.orientation_xyzw = {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z),
                              static_cast<float>(q.w)};
        s.angular_velocity = {static_cast<float>(rates(0)), static_cast<float>(rates(1)), static_cast<float>(rates(2))};
        if (ahrs_.publish(s, 8, now)) {
            ++counters_.solutions;
        } else if (!ahrs_.silent()) {
            ++failures;
        }
    }
    serviceNodes(now);
    return failures;
}

void DronecanVehicleIo::serviceNodes(std::uint64_t now) {
    ahrs_.service(now);
    escNode_.service(now);
    serviceTimeMaster(now);
}

unsigned DronecanVehicleIo::publishImu(std::int64_t k, const hal::ImuSample& s) {
    const std::uint64_t now = micros(k);
    setSilence(k);
    unsigned failures = 0;
    if (divider_ != 0 && k % static_cast<std::int64_t>(divider_) == 0 && ahrs_.hasId()) {
        dronecan::AhrsRawIMU m{};
        m.timestamp.usec = now;
        m.integration_interval = -1.0f;  // no integrated samples (DSDL: non-positive)
        m.rate_gyro_latest = s.gyro;
        m.accelerometer_latest = s.accel;
        if (ahrs_.publish(m, 8, now)) {
            ++counters_.rawImu;
        } else if (!ahrs_.silent()) {
            ++failures;
        }
    }
    serviceNodes(now);
    return failures;
}

unsigned DronecanVehicleIo::publishMag(std::int64_t k, const hal::MagSample& s) {
    const std::uint64_t now = micros(k);
    setSilence(k);
    if (!ahrs_.hasId()) return 0;
    dronecan::AhrsMagneticFieldStrength2 m{};
    m.sensor_id = 0;
    m.magnetic_field_ga = s.field;
    // Priority 8, RawIMU's: VehicleNode publishes the step's magnetometer sample before its IMU
    // sample, and with equal priorities the lower data type ID (1002 < 1003) also wins the
    // arbitration, so the field is on the wire ahead of RawIMU's seven frames. An FC that ticks
    // when RawIMU completes (the bxCAN image's superloop) then takes the step's field before its
    // tick, as the lock-step runs (in-process, PIL) do. At 16 it followed RawIMU and came 0.1 ms
    // after the tick: one tick late, a stream of its own (tests/test_board_bxcan.cpp).
    if (ahrs_.publish(m, 8, now)) {
        ++counters_.magneticFields;
        return 0;
    }
    return ahrs_.silent() ? 0u : 1u;
}

void DronecanVehicleIo::escOutputs(VehicleInbox& in, bool zero) {
    if (in.motors == nullptr) return;
    if (zero) outputs_.fill(0);
    in.motors->command(outputs_);
}

void DronecanVehicleIo::publishEscStatus(std::uint64_t now, const MotorModel& motors) {
    for (std::size_t i = 0; i < control::kMotorCount; ++i) {
        const EscReading r = escModel_.reading(motors, i);
        dronecan::EscStatus st{};
        st.error_count = r.errorCount;
        st.voltage = static_cast<float>(r.voltage);
        st.current = static_cast<float>(r.current);
        st.temperature = static_cast<float>(r.temperature);
        st.rpm = static_cast<std::int32_t>(std::lround(r.rpm));
        st.power_rating_pct = static_cast<std::uint8_t>(std::clamp<long>(std::lround(r.powerPct), 0, 127));
        st.esc_index = static_cast<std::uint8_t>(i);
        if (!escNode_.publish(st, 16, now)) continue;
        ++esc_.escStatusSent;
        // What went out, as a receiver decodes it (float16 fields rounded).
        dronecan::Payload<dronecan::EscStatus> p;
        dronecan::EscStatus back{};
        if (dronecan::encode(st, p).ok() && dronecan::decode(p.view(), back) == dronecan::Error::None) {
            escSent_[i] = {static_cast<double>(back.rpm), back.voltage, back.current, back.temperature};
            escSentAny_ = true;
        }
    }
}

const std::array<std::array<double, 4>, 4>* DronecanVehicleIo::escTelemetry() const noexcept {
    return escSentAny_ ? &escSent_ : nullptr;
}

bool DronecanVehicleIo::takeSafety(const dronecan::RxTransfer& t, VehicleInbox* in) {
    using namespace dronecan;
    if (isMessage<IndicationSafetyState>(t)) {
        IndicationSafetyState st{};
        if (!decoded(t, st)) return true;
        ++esc_.safetyStates;
        if (!cfg_.vehicleDronecan.escWaitSafety) return true;
        // AP_Periph: 255 turns the safety off (outputs live), any other value on (outputs off at once).
        const bool off = st.status == IndicationSafetyState::kStatusSafetyOff;
        if (off) ++esc_.safetyOffSeen;
        if (safetyOff_ && !off && in != nullptr) escOutputs(*in, true);
        safetyOff_ = off;
        return true;
    }
    if (isMessage<SafetyArmingStatus>(t)) {
        // AP_Periph only notes it (its soft-armed flag); its outputs follow the safety state.
        SafetyArmingStatus st{};
        if (decoded(t, st)) ++esc_.armingStatuses;
        return true;
    }
    return false;
}

bool DronecanVehicleIo::poll(std::int64_t k, VehicleInbox& in) {
    bool got = false;
    const std::uint64_t now = micros(k);
    setSilence(k);
    // The command digest sees every accepted frame of the command the vehicle flies on.
    const std::uint16_t commandType = in.motors != nullptr ? dronecan::EscRawCommand::kDataTypeId
                                                           : dronecan::ActuatorArrayCommand::kDataTypeId;
    auto tap = [&](const hal::CanFrame& f, const dronecan::RxResult& r) {
        if (r.accepted() && dronecan::parseId(f.id).dataTypeId == commandType &&
            dronecan::parseId(f.id).kind == dronecan::TransferKind::Message) {
            tapCommand(f);
        }
    };
    auto noFrame = [](const hal::CanFrame&, const dronecan::RxResult&) {};
    ahrs_.poll(now, [&](const dronecan::RxTransfer& t) {
        using namespace dronecan;
        if (isMessage<AttitudeTarget>(t)) {
            AttitudeTarget a{};
            if (!decoded(t, a)) return;
            // The FC takes a target its law's check accepts; so does the row's reference.
            const Eigen::Vector3d v(a.roll, a.pitch, a.yaw);
            if (control::checkTarget<double>(v, pitchLimit_) == control::TargetCheck::Accepted) {
                in.view.ref = v;
                ++counters_.targets;
            }
        }
    }, noFrame);
    escNode_.poll(now, [&](const dronecan::RxTransfer& t) {
        using namespace dronecan;
        if (isMessage<ActuatorArrayCommand>(t)) {
            ActuatorArrayCommand a{};
            if (!decoded(t, a)) return;
            ++counters_.arrayCommands;
            for (const ActuatorCommand& c : a.commands) {
                for (std::size_t i = 0; i < 3; ++i) {
                    if (c.command_type == ActuatorCommand::kCommandTypeForce && c.actuator_id == actuatorIds_[i]) {
                        // FORCE: the configured IDs, the moment in N m.
                        in.applied(static_cast<Eigen::Index>(i)) = c.command_value;
                    } else if (c.command_type == ActuatorCommand::kCommandTypeUnitless && c.actuator_id == servoIds_[i]) {
                        // UNITLESS: the servo IDs (1, 2, 3), the share -1 .. 1 of the moment limit in force.
                        const double share = std::clamp(static_cast<double>(c.command_value), -1.0, 1.0);
                        in.applied(static_cast<Eigen::Index>(i)) = share * momentLimits_[i];
                        ++esc_.unitlessCommands;
                    }
                }
            }
            if (in.motors == nullptr) {  // the moments are the command
                ++in.counters.commandsApplied;
                got = true;
            }
        } else if (isMessage<EscRawCommand>(t)) {
            EscRawCommand e{};
            if (!decoded(t, e)) return;
            ++counters_.rawCommands;
            if (in.motors == nullptr) return;
            // AP_Periph: the first values drive its ESCs, negative ones as 0 (no reversal); values
            // beyond its ESCs are ignored; a shorter command leaves the others as they were.
            const std::size_t n = std::min<std::size_t>(e.cmd.size, control::kMotorCount);
            if (e.cmd.size > control::kMotorCount) esc_.ignoredIndices += e.cmd.size - control::kMotorCount;
            for (std::size_t i = 0; i < n; ++i) {
                const std::int16_t v = e.cmd.items[i];
                if (v < 0) ++esc_.clampedValues;
                outputs_[i] = v < 0 ? std::int16_t{0} : v;
            }
            commandSeen_ = true;
            timedOut_ = false;
            lastCommandUs_ = now;
            if (!safetyOff_) ++esc_.gatedCommands;
            escOutputs(in, !safetyOff_);  // safety on: the outputs stay off
            ++in.counters.commandsApplied;
            got = true;
        } else {
            (void)takeSafety(t, &in);
        }
    }, tap);
    if (time_) time_->poll(now, [](const dronecan::RxTransfer&) {}, noFrame);
    if (in.motors != nullptr && k != lastEscStepK_) {  // once a step, however often it is polled
        lastEscStepK_ = k;
        // AP_Periph's command timeout: the outputs go to 0 once no RawCommand came for it.
        const double timeout = cfg_.vehicleDronecan.escCommandTimeout;
        if (commandSeen_ && !timedOut_ && timeout > 0 &&
            static_cast<double>(now - lastCommandUs_) >= timeout * 1e6 - 0.5) {
            timedOut_ = true;
            ++esc_.commandTimeouts;
            escOutputs(in, true);
        }
        if (k > 0) escModel_.step(*in.motors, dt_);
        if (escDivider_ != 0 && k % static_cast<std::int64_t>(escDivider_) == 0) publishEscStatus(now, *in.motors);
    }
    return got;
}

std::vector<SimNodeReport> DronecanVehicleIo::nodeReports() const {
    std::vector<SimNodeReport> r{ahrs_.report(), escNode_.report()};
    if (time_) r.push_back(time_->report());
    return r;
}

dronecan::RxCounters DronecanVehicleIo::rxCounters() const noexcept {
    dronecan::RxCounters a = ahrs_.io().rxCounters();
    const dronecan::RxCounters& b = escNode_.io().rxCounters();
    a.accepted += b.accepted;
    a.notForUs += b.notForUs;
    a.malformed += b.malformed;
    a.unknownType += b.unknownType;
    a.missingStart += b.missingStart;
    a.badToggle += b.badToggle;
    a.wrongTransferId += b.wrongTransferId;
    a.crcMismatch += b.crcMismatch;
    a.overlong += b.overlong;
    a.noSlot += b.noSlot;
    a.otherInterface += b.otherInterface;
    a.transfers += b.transfers;
    a.abandoned += b.abandoned;
    return a;
}

dronecan::InterfaceCounters DronecanVehicleIo::interfaceCounters(std::size_t i) const noexcept {
    dronecan::InterfaceCounters c = ahrs_.io().interfaceCounters(i);
    auto add = [&](const SimNode& n) {
        const dronecan::InterfaceCounters& x = n.io().interfaceCounters(i);
        c.framesSent += x.framesSent;
        c.framesRefused += x.framesRefused;
        c.framesReceived += x.framesReceived;
        c.duplicatesDropped += x.duplicatesDropped;
    };
    add(escNode_);
    if (time_) add(*time_);
    return c;
}

// ---- a ground station --------------------------------------------------------------------------
DronecanGroundIo::DronecanGroundIo(hal::CanBus& bus, const SilConfig& /*cfg*/) noexcept
    : io_(bus, DronecanProfile::kGroundNodeId, std::span<const dronecan::KnownType>{}) {}

void DronecanGroundIo::sendTarget(const Triple& target, std::uint64_t nowUs) {
    dronecan::AttitudeTarget t{};
    t.roll = static_cast<float>(target[0]);
    t.pitch = static_cast<float>(target[1]);
    t.yaw = static_cast<float>(target[2]);
    (void)io_.publish(t, 16, nowUs);
}

// ---- the rules ---------------------------------------------------------------------------------
void DronecanProfile::validate(const SilConfig& c) {
    if (c.transport != Transport::Can) {
        fail("protocol \"dronecan\" needs transport \"can\": DroneCAN's transfers travel as CAN frames, transport "
             "\"hal\" has none (leave 'transport' unset: the DroneCAN profile's default is \"can\")");
    }
    if (c.faults.anyButDronecan()) {
        fail("fault injection acts on the fsmc protocol's frames: not with protocol \"dronecan\" (which takes "
             "'faults.bus_kill' and 'faults.node_silence' only)");
    }
    if (c.vehicleDronecan.nodeId == c.fc.dronecan.nodeId) {
        fail("'dronecan.vehicle_node_id' must differ from 'dronecan.node_id'");
    }
    const auto& v = c.vehicleDronecan;
    if (v.escNodeId == c.fc.dronecan.nodeId || v.escNodeId == v.nodeId) {
        fail("'dronecan.esc_node_id' must differ from 'dronecan.node_id' and 'dronecan.vehicle_node_id'");
    }
    if (v.timeMasterNodeId != 0 && (v.timeMasterNodeId == c.fc.dronecan.nodeId || v.timeMasterNodeId == v.nodeId ||
                                    v.timeMasterNodeId == v.escNodeId)) {
        fail("'dronecan.time_master_node_id' must differ from the other nodes' IDs ('dronecan.node_id', "
             "'dronecan.vehicle_node_id', 'dronecan.esc_node_id')");
    }
    if (!(v.escStatusHz <= 1.0 / c.dt() + 1e-9)) fail("'dronecan.esc_status_hz' must be in [0, 1/dt] Hz");
    if (v.dynamicIds && (v.nodeId > 125 || v.escNodeId > 125)) {
        fail("with 'dronecan.dynamic_ids' the preferred IDs 'dronecan.vehicle_node_id' and 'dronecan.esc_node_id' "
             "must be 1 … 125 (126 and 127 are not allocated: the specification keeps them for tools)");
    }
    if (!c.setpoints.empty() &&
        (c.fc.dronecan.nodeId == kGroundNodeId || c.vehicleDronecan.nodeId == kGroundNodeId ||
         c.vehicleDronecan.escNodeId == kGroundNodeId || c.vehicleDronecan.timeMasterNodeId == kGroundNodeId)) {
        fail("'setpoints' come from DroneCAN node 127 (the ground station): 'dronecan.node_id', "
             "'dronecan.vehicle_node_id', 'dronecan.esc_node_id' and 'dronecan.time_master_node_id' must not be 127");
    }
    const auto& ids = c.fc.dronecan.actuatorIds;
    if (ids[0] == ids[1] || ids[1] == ids[2] || ids[0] == ids[2]) fail("the three 'dronecan.actuator_id_*' must differ");
    if (!(c.vehicleDronecan.ahrsHz <= 1.0 / c.dt() + 1e-9)) fail("'dronecan.ahrs_hz' must be in [0, 1/dt] Hz");
    if (!(c.fc.dronecan.monitorHz <= 1.0 / c.dt() + 1e-9)) fail("'dronecan.monitor_hz' must be in [0, 1/dt] Hz");
    const double load = dronecanBusLoad(c);
    if (!(load <= kMaxLoad)) {
        char dt[32];
        std::snprintf(dt, sizeof dt, "%g", c.dt());
        char fits[32];
        std::snprintf(fits, sizeof fits, "%g", node::kDronecanPeriodS);
        std::string hint = std::string("lengthen 'dt' (the DroneCAN profile's default ") + fits + " s fits) or lower the rates";
        if (c.fc.sensors == node::SensorSource::Imu) {
            // ahrs.RawIMU (7 frames a sample) is the row that overloads: the fastest rate of one
            // sample every n periods that fits, if any does.
            for (int n = 2; n <= 16; ++n) {
                SilConfig slower = c;
                slower.vehicleDronecan.ahrsHz = 1.0 / c.dt() / n;
                if (dronecanBusLoad(slower) <= kMaxLoad) {
                    std::snprintf(fits, sizeof fits, "%g", slower.vehicleDronecan.ahrsHz);
                    hint = std::string("lower 'dronecan.ahrs_hz', the rate of the 7-frame ahrs.RawIMU, and 'estimator.imu_rate_hz' with it (") + fits +
                           " Hz fits), or lengthen 'dt'";
                    break;
                }
            }
        }
        fail("DroneCAN at 'dt' " + std::string(dt) + " s and these rates loads a 1 Mbit/s bus to " + percent(load) +
             " in the worst case (docs/dronecan.md), above " + percent(kMaxLoad) + ": " + hint);
    }
}

}  // namespace fsmc::sim
