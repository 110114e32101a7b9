// A register-level model of the STM32F4's bxCAN peripheral (RM0090 §32; registers §32.9), on the
// host, behind the same `CanRegs` struct the board's driver is handed.
//
// How it hooks in: on the host every bxCAN register is a `CanReg` whose stores are told to the
// observer of its block (`CanRegisterHooks`). The model attaches itself to one `CanRegs` block,
// finds which register a store hit by its offset in the block and gives the register the value the
// hardware would hold after the write (rc_w1 bits cleared, read-only bits restored, TXRQ taken,
// RFOM releasing the output mailbox, writes refused where RM0090 refuses them). Time advances only
// in `step(nowUs)`: frames take their wire time, so a step sends only what fits before `nowUs`.
// Frames go out on, and come in from, the `hal::CanBus& wire` the model is given (a
// `VirtualCanPort` of a `VirtualCanNetwork`, usually).
//
// What it models:
//  - Modes (§32.4): sleep (the reset state), initialisation, normal; MCR.INRQ/SLEEP answered in
//    MSR.INAK/SLAK at once, except that leaving initialisation or sleep for normal mode needs 11
//    recessive bits: at once on a healthy bus, never while the bus is stuck dominant (the request
//    completes when the bus is released). MCR.RESET (master reset, filters
//    kept), AWUM (a frame on the wire wakes a sleeping controller; that frame is lost), SLAKI/WKUI.
//    BTR is writable only in initialisation mode; the bit time is (BRP+1) x (1 + TS1+1 + TS2+1)
//    cycles of pclk1.
//  - Transmission (§32.7.1): three mailboxes (writable only while empty), TXRQ, the priority rule
//    (MCR.TXFP = 0: lowest identifier by the arbitration field, equal identifiers: lower mailbox;
//    TXFP = 1: request order), TSR's RQCP/TXOK/ALST/TERR per mailbox (rc_w1; clearing RQCP clears
//    the other three), TME, CODE (next empty mailbox, or the lowest-priority one when all three are
//    pending), LOW (set only while more than one is pending), ABRQ (a pending request is removed at
//    once; a frame on the wire completes or fails first), NART (0: retransmit after an error or a
//    lost arbitration; 1: one attempt). A frame's wire time is its exact length in bits: SOF,
//    arbitration, control, data, CRC-15 (computed), the stuff bits of that actual bit stream, CRC
//    delimiter, ACK slot and delimiter, EOF, 3 bits of intermission; a failed attempt takes the bits
//    up to its error plus error flag (6), error delimiter (8) and intermission (3); an error-passive
//    transmitter waits 8 more bits (suspend transmission).
//  - Reception (§32.7.4, §32.7.5): the filter banks with the hardware's rules: FM1R list/mask,
//    FS1R 16/32-bit scale (16-bit layout STID[10:0] RTR IDE EXID[17:15]; 32-bit layout STID EXID IDE
//    RTR), FFA1R FIFO assignment, FA1R active, FMR.FINIT (no reception while set); only the
//    controller's banks (CAN1: below FMR.CAN2SB, CAN2: from it; a CAN2 model reads CAN1's block);
//    the filter match index numbered per FIFO over the controller's banks in bank order, active or
//    not (32-bit mask: 1, 32-bit list: 2, 16-bit mask: 2, 16-bit list: 4 per bank); among matching
//    filters a 32-bit one wins over a 16-bit one, then list over mask, then the lower bank/slot. A
//    frame no active filter takes is dropped (still acknowledged and counted as a good reception).
//    FIFO 0 and 1, three deep: FMP, FULL, FOVR (rc_w1), RFLM (locked: the new frame is dropped; not
//    locked: the newest stored one is overwritten), the output mailbox (RIR, RDTR with FMI and
//    DLC, RDLR, RDHR; read-only) and RFOM. Loopback (BTR.LBKM: own frames received, the wire's
//    input ignored, acknowledge errors ignored) and silent mode (BTR.SILM: receives, starts no
//    transmission; with LBKM as well nothing reaches the wire).
//  - Interrupt lines (§32.8): `pendingIrqs()` is what IER and the flags assert: TX = TMEIE & any
//    RQCP; RX0/RX1 = FMPIE & FMP != 0 | FFIE & FULL | FOVIE & FOVR; SCE = ERRIE & ERRI | WKUIE &
//    WKUI | SLKIE & SLAKI. ERRI is set when EWGF, EPVF or BOFF changes (set, or cleared: leaving
//    error-warning, error-passive or bus-off interrupts too) with EWGIE/EPVIE/BOFIE, and when LEC
//    is set to a non-zero code with LECIE. RM0090 says "set when a bit of CAN_ESR has been set on
//    error detection and the corresponding interrupt is enabled"; its figure ORs the flags with
//    their enables, which could be read as level-sensitive (ERRI set again at once while, say,
//    EWGF stays set). The model takes the edges: a handler that reads ESR and clears ERRI is called
//    once per change, not in a loop.
//  - Fault confinement (ISO 11898-1, RM0090 §32.7.6): TEC +8 per transmit error and -1 per
//    success, except an error-passive transmitter's acknowledge error (ISO's exception: a lone node
//    stays error-passive at 128 and never goes bus-off); REC +1 per receive error (+8 for the
//    error kind ISO gives 8 for), -1 per good frame, back to 120 from above 127 (bxCAN's value in
//    ISO's 119..127). EWGF at 96, EPVF above 127, BOFF when TEC passes 255 (ESR shows TEC
//    saturated at 255 then). LEC: 0 after a good frame, 3 acknowledge, 4 bit recessive, 5 bit
//    dominant, 6 CRC. Bus-off: no transmission, no reception; recovery after 128 x 11 recessive bits
//    (1408 bit times of healthy bus, in normal mode), started at bus-off entry with MCR.ABOM,
//    otherwise by software's INRQ 1 -> 0; recovery clears TEC, REC and the flags.
//  - Fault injection: transmit bit errors, lost arbitrations, a bus stuck dominant, receive errors,
//    a disconnected wire; counters of what the model did.
//
// What it does not model: bit-level arbitration against other nodes' simultaneous frames (the
// wire's order is the order of `send` calls; a lost arbitration happens only when injected); the
// wire time of other nodes' frames (frames from the wire are taken at each step, between the
// model's own frames); time-triggered mode (TTCM, TGT, the TIME stamps stay 0); the debug freeze
// (DBF); overload frames; the exact error counting of a stuck-dominant bus (each attempt fails with
// one +8, one attempt per 16 bit times; REC does not move) and of receivers; remote frames on the
// wire (hal::CanFrame has no RTR flag: a remote frame is transmitted, timed and looped back, but
// not handed to the wire; counted). Entering initialisation or sleep mode is immediate: a frame on
// the wire at that moment completes with the outcome it was going to have. Acknowledgement:
// a connected wire is assumed to have another node that acknowledges.
//
// Host only, one thread. Not copyable (the hook holds its address).
#pragma once

#include <array>
#include <cstdint>
#include <deque>

#include "fsmc/hal/can.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"

namespace fsmc::sim {

/// Which interrupt lines the peripheral asserts now (CANx_TX, CANx_RX0, CANx_RX1, CANx_SCE).
struct BxCanIrqs {
    bool tx = false;
    bool rx0 = false;
    bool rx1 = false;
    bool sce = false;
    [[nodiscard]] bool any() const noexcept { return tx || rx0 || rx1 || sce; }
};

/// What the model did since construction (a master reset does not clear them).
struct BxCanModelCounters {
    std::uint64_t txAttempts = 0;        ///< transmission attempts started (each retry counts)
    std::uint64_t framesSent = 0;        ///< frames transmitted without error
    std::uint64_t txErrors = 0;          ///< attempts that failed with an error (bit, acknowledge)
    std::uint64_t arbitrationLost = 0;   ///< attempts that lost arbitration (injected)
    std::uint64_t aborts = 0;            ///< requests removed by ABRQ before being sent
    std::uint64_t framesReceived = 0;    ///< good frames stored in a FIFO (loopback included)
    std::uint64_t framesFiltered = 0;    ///< good frames no active filter took
    std::uint64_t fifoOverruns = 0;      ///< frames lost to a full FIFO (FOVR events)
    std::uint64_t rxErrors = 0;          ///< frames received with an error (injected)
    std::uint64_t framesIgnored = 0;     ///< wire frames not received: not in normal mode, bus-off,
                                         ///< stuck, disconnected, loopback, filters in init
    std::uint64_t remoteNotOnWire = 0;   ///< remote frames sent but not handed to the wire
    std::uint64_t wireRefused = 0;       ///< frames sent whose hand-over the wire refused (its send not Done)
    std::uint64_t busOffEntries = 0;     ///< times TEC passed 255
    std::uint64_t recoveries = 0;        ///< bus-off recoveries completed
    std::uint64_t busOffTimeUs = 0;      ///< time spent in bus-off [µs] (completed periods and the current one up to the last step)
};

class BxCanModel final : public fsmc::hal::stm32f4::CanRegisterObserver {
public:
    using CanRegs = fsmc::hal::stm32f4::CanRegs;
    using CanReg = fsmc::hal::stm32f4::CanReg;

    enum class Controller : std::uint8_t { Can1, Can2 };
    /// What a receive error does to REC (ISO 11898-1 §12.1.4.2): most errors +1; a receiver that
    /// sees a dominant bit right after its own error flag +8.
    enum class RxErrorKind : std::uint8_t { Crc, DominantAfterErrorFlag };

    /// `regs`: the block the driver is handed; the model resets it to RM0090's reset values and
    /// attaches to it. `wire`: where frames go and come from. `pclk1Hz`: the APB1 clock (the bit
    /// time's base), > 0. A CAN2 model needs `can1Regs`, CAN1's block, for the shared filters (FMR,
    /// FM1R, FS1R, FFA1R, FA1R, the banks); a CAN1 model owns them in `regs` and ignores
    /// `can1Regs`. CAN1's model (constructed first) applies RM0090's write rules to the filter
    /// registers; a CAN2 model without one resets them itself and reads them as written. Throws std::invalid_argument for pclk1Hz = 0, a CAN2 model without CAN1's
    /// block, or when CanRegisterHooks is full.
    BxCanModel(CanRegs& regs, fsmc::hal::CanBus& wire, std::uint32_t pclk1Hz,
               Controller controller = Controller::Can1, CanRegs* can1Regs = nullptr);
    virtual ~BxCanModel();  // public and virtual: the observer base has a vtable
    BxCanModel(const BxCanModel&) = delete;
    BxCanModel& operator=(const BxCanModel&) = delete;

    /// Advance the model's time to `nowUs` (µs; earlier than the last step: no time passes):
    /// takes the wire's frames in, completes what the bus would by then (transmissions, mode
    /// changes, bus-off recovery).
    void step(std::uint64_t nowUs) noexcept;
    [[nodiscard]] std::uint64_t nowUs() const noexcept;

    /// The interrupt lines asserted now.
    [[nodiscard]] BxCanIrqs pendingIrqs() const noexcept;

    // --- fault injection ----------------------------------------------------------------------
    /// The next n transmission attempts fail with a bit error (LEC 5, bit dominant), TEC +8 each.
    void injectTransmitBitErrors(std::uint32_t n) noexcept { txBitErrors_ += n; }
    /// The next n transmission attempts lose arbitration (ALST; counters unchanged).
    void injectArbitrationLoss(std::uint32_t n) noexcept { arbitrationLosses_ += n; }
    /// The next n frames from the wire arrive damaged (LEC 6, CRC error): not stored, REC +1 (+8
    /// for DominantAfterErrorFlag).
    void injectReceiveErrors(std::uint32_t n, RxErrorKind kind = RxErrorKind::Crc) noexcept {
        rxErrors_ += n;
        rxErrorKind_ = kind;
    }
    /// The bus stuck dominant: every attempt fails (LEC 4, bit recessive, TEC +8), nothing is
    /// received, initialisation is never left, bus-off never recovers while stuck; recovery counts
    /// afresh once released.
    void setStuckDominant(bool stuck) noexcept;
    /// Disconnect the wire (a killed bus: nothing received, no acknowledgement, so every attempt
    /// fails with an acknowledge error, LEC 3) or reconnect it.
    void setConnected(bool connected) noexcept { connected_ = connected; }
    [[nodiscard]] bool connected() const noexcept { return connected_; }

    // --- what the model did -------------------------------------------------------------------
    [[nodiscard]] BxCanModelCounters counters() const noexcept;
    /// The transmit and receive error counters (TEC may exceed 255 in bus-off; ESR shows 255).
    [[nodiscard]] unsigned transmitErrorCounter() const noexcept { return tec_; }
    [[nodiscard]] unsigned receiveErrorCounter() const noexcept { return rec_; }

    /// One bit time in pclk1 cycles, from BTR: (BRP+1) x (1 + TS1+1 + TS2+1).
    [[nodiscard]] std::uint64_t bitCycles() const noexcept;
    /// A data or remote frame's length on the wire in bits, stuff bits of its actual bit stream
    /// included, from SOF to the end of the 3-bit intermission. `dlc` 0..15 (more than 8 sends 8
    /// bytes).
    [[nodiscard]] static unsigned frameBits(std::uint32_t id, bool extended, bool remote, std::uint8_t dlc,
                                            const std::array<std::uint8_t, 8>& data) noexcept;

    void written(CanReg& reg, std::uint32_t previous) noexcept override;

private:
    enum class Mode : std::uint8_t { Sleep, Init, Normal };
    enum class Outcome : std::uint8_t { Ok, BitError, StuckError, AckError, ArbitrationLost };
    struct Stored {
        std::uint32_t rir = 0, rdtr = 0, rdlr = 0, rdhr = 0;
    };
    struct WireFrame {
        std::uint32_t id = 0;
        bool extended = false;
        bool remote = false;
        std::uint8_t dlc = 0;  // 0..15 as in the register
        std::array<std::uint8_t, 8> data{};
    };

    void masterReset() noexcept;
    void writeMcr(std::uint32_t previous, std::uint32_t v) noexcept;
    void enterMode(Mode m) noexcept;
    bool tryLeaveToNormal() noexcept;
    void writeTsr(std::uint32_t previous, std::uint32_t v) noexcept;
    void writeRfr(unsigned fifo, std::uint32_t previous, std::uint32_t v) noexcept;
    void writeTir(unsigned box, std::uint32_t previous, std::uint32_t v) noexcept;
    void refreshTsr() noexcept;
    void refreshRfr(unsigned fifo) noexcept;
    void refreshMsr() noexcept;
    void updateEsr(std::uint32_t lec, bool lecSet) noexcept;
    int nextMailbox() const noexcept;
    void startAttempt(unsigned box) noexcept;
    void finishAttempt() noexcept;
    void completeMailbox(unsigned box, std::uint32_t statusBits) noexcept;
    void receiveFromWire() noexcept;
    void arbitrateIncoming() noexcept;
    void takeWireFrame(const fsmc::hal::CanFrame& cf) noexcept;
    void receiveGood(const WireFrame& f) noexcept;
    void storeFiltered(const WireFrame& f) noexcept;
    void enterBusOff() noexcept;
    void recover(std::uint64_t at) noexcept;
    [[nodiscard]] WireFrame mailboxFrame(unsigned box) const noexcept;
    [[nodiscard]] bool errorPassive() const noexcept { return tec_ > 127 || rec_ > 127; }
    [[nodiscard]] bool loopback() const noexcept { return (regs_.BTR & CanRegs::BTR_LBKM) != 0; }
    [[nodiscard]] bool silent() const noexcept { return (regs_.BTR & CanRegs::BTR_SILM) != 0; }
    [[nodiscard]] std::uint64_t cyclesToUs(std::uint64_t c) const noexcept;

    CanRegs& regs_;
    CanRegs& filters_;  // CAN1's block (this one for CAN1)
    fsmc::hal::CanBus& wire_;
    std::uint32_t pclk1Hz_;
    Controller controller_;

    Mode mode_ = Mode::Sleep;
    bool normalRequested_ = false;  // INRQ = SLEEP = 0 written, waiting for 11 recessive bits
    std::uint64_t t_ = 0;           // model time [pclk1 cycles]
    std::uint64_t wireFree_ = 0;    // the earliest start of our next attempt [cycles]
    std::array<std::uint64_t, 3> requestSeq_{};
    std::uint64_t seq_ = 0;
    int inFlight_ = -1;  // the mailbox on the wire
    std::uint64_t inFlightEnd_ = 0;
    /// Frames other nodes put on the wire, in order, not yet received: each takes its own bit
    /// time on the wire (shared with ours: one frame at a time, the lower identifier first when
    /// two start together), so a burst reaches the FIFO frame by frame, as the bus delivers it.
    struct Incoming {
        fsmc::hal::CanFrame frame;
        std::uint64_t arrival = 0;  // [cycles] when it was handed to the wire
    };
    std::deque<Incoming> incoming_;
    bool rxOnWire_ = false;          // incoming_.front() is being received
    std::uint64_t rxEnd_ = 0;        // its end [cycles]
    std::uint64_t wireBusyUntil_ = 0;  // the end of the last frame on the wire, ours or another's
    Outcome inFlightOutcome_ = Outcome::Ok;
    std::array<std::array<Stored, 3>, 2> fifo_{};
    std::array<unsigned, 2> fifoCount_{};
    std::array<bool, 2> full_{}, overrun_{};

    unsigned tec_ = 0;
    unsigned rec_ = 0;
    bool busOff_ = false;
    bool recoveryArmed_ = false;
    std::uint64_t recoveryStart_ = 0;
    std::uint64_t busOffSince_ = 0;
    std::uint64_t busOffCycles_ = 0;

    std::uint32_t txBitErrors_ = 0;
    std::uint32_t arbitrationLosses_ = 0;
    std::uint32_t rxErrors_ = 0;
    RxErrorKind rxErrorKind_ = RxErrorKind::Crc;
    bool stuck_ = false;
    bool connected_ = true;
    BxCanModelCounters counters_{};
};

}  // namespace fsmc::sim
