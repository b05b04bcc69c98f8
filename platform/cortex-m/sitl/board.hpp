// The few mps2 (QEMU mps2-an500 / an386) peripherals the SITL images use: the CMSDK UART,
// the CMSDK timers, the NVIC, a vector table in RAM, and the stack's high-water mark.
//
// Addresses and interrupt numbers are QEMU 7.2's hw/arm/mps2.c (confirmed by experiment):
// UART0 at 0x40004000, its receive interrupt IRQ 0 and transmit IRQ 1; timer 0 at 0x40000000
// (IRQ 8), timer 1 at 0x40001000 (IRQ 9); peripheral clock 25 MHz. QEMU's CMSDK UART holds one
// received byte at a time (no FIFO): the receive interrupt takes it, or the line waits. Its
// interrupt status bits are latched: the handler clears the receive bit first, then reads
// every byte waiting, so a byte that lands in between raises the interrupt again (clearing
// after the reads can lose one and stall the line). Under -icount shift=0 a timer tick is
// 40 emulated instructions (25 MHz against 1 instruction per ns).
//
// startup.c's vector table is in flash and sends every external interrupt to its "unexpected
// interrupt" exit; install_vector_table() copies it to RAM (VTOR) so that an image can put its
// own handlers in.
#pragma once

#include <cstddef>
#include <cstdint>

extern "C" {
void Reset_Handler(void);
void NMI_Handler(void);
void HardFault_Handler(void);
void MemManage_Handler(void);
void BusFault_Handler(void);
void UsageFault_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void);
extern std::uint32_t __stack_top[];
extern std::uint32_t __stack_bottom[];
}

namespace ccge_fw::board {

inline volatile std::uint32_t& reg(std::uint32_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

inline constexpr std::uint32_t kPeripheralHz = 25000000u;
inline constexpr std::uint32_t kInstructionsPerTick = 40u;  // -icount shift=0

// --- interrupts ----------------------------------------------------------------------------

inline constexpr int kUart0RxIrq = 0;
inline constexpr int kUart0TxIrq = 1;
inline constexpr int kTimer0Irq = 8;
inline constexpr int kTimer1Irq = 9;
inline constexpr int kExternalIrqs = 32;

using Handler = void (*)();

inline void enable_irq(int irq) { reg(0xE000E100u + 4u * (irq / 32)) = 1u << (irq % 32); }
inline void disable_irq(int irq) { reg(0xE000E180u + 4u * (irq / 32)) = 1u << (irq % 32); }
inline void pend_irq(int irq) { reg(0xE000E200u + 4u * (irq / 32)) = 1u << (irq % 32); }
// Priority 0 is the highest; QEMU's NVIC keeps the top bits, so use multiples of 0x20.
inline void set_priority(int irq, std::uint8_t priority) {
  *reinterpret_cast<volatile std::uint8_t*>(0xE000E400u + static_cast<std::uint32_t>(irq)) =
      priority;
}
inline void barrier() { __asm__ volatile("dsb\n isb" ::: "memory"); }

// Masks interrupts, runs f, and if it returns false sleeps until an interrupt is pending
// (WFI wakes on a pending interrupt even while masked), then unmasks so it is taken. This
// closes the window between "nothing to do" and sleeping in which an interrupt could post
// work and then never wake the loop.
template <typename F>
void sleep_unless(F&& has_work) {
  __asm__ volatile("cpsid i" ::: "memory");
  if (!has_work()) __asm__ volatile("dsb\n wfi" ::: "memory");
  __asm__ volatile("cpsie i\n isb" ::: "memory");
}

alignas(256) inline Handler g_vectors[16 + kExternalIrqs];

inline void install_vector_table() {
  for (Handler& h : g_vectors) h = Default_Handler;
  g_vectors[0] = reinterpret_cast<Handler>(__stack_top);
  g_vectors[1] = Reset_Handler;
  g_vectors[2] = NMI_Handler;
  g_vectors[3] = HardFault_Handler;
  g_vectors[4] = MemManage_Handler;
  g_vectors[5] = BusFault_Handler;
  g_vectors[6] = UsageFault_Handler;
  g_vectors[15] = SysTick_Handler;
  reg(0xE000ED08u) = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(g_vectors));
  barrier();
}
inline void set_handler(int irq, Handler h) { g_vectors[16 + irq] = h; }

// --- CMSDK UART ----------------------------------------------------------------------------

class Uart {
 public:
  explicit constexpr Uart(std::uint32_t base) : base_(base) {}
  // Receive and transmit on, the receive interrupt on (transmission is polled).
  void start() const {
    reg(base_ + kBaudDiv) = kPeripheralHz / 115200u;  // QEMU wants >= 16; not a throttle
    reg(base_ + kCtrl) = kTxEnable | kRxEnable | kRxIrqEnable;
  }
  void clear_rx_interrupt() const { reg(base_ + kIntClear) = kRxIrq; }
  bool rx_full() const { return (reg(base_ + kState) & kRxFull) != 0; }
  std::uint8_t read() const { return static_cast<std::uint8_t>(reg(base_ + kData)); }
  void write(std::uint8_t b) const {
    while ((reg(base_ + kState) & kTxFull) != 0) {
    }
    reg(base_ + kData) = b;
  }
  void write(const std::uint8_t* p, std::size_t n) const {
    for (std::size_t i = 0; i < n; ++i) write(p[i]);
  }

 private:
  static constexpr std::uint32_t kData = 0x0, kState = 0x4, kCtrl = 0x8, kIntClear = 0xC,
                                 kBaudDiv = 0x10;
  static constexpr std::uint32_t kTxFull = 1, kRxFull = 2;
  static constexpr std::uint32_t kTxEnable = 1, kRxEnable = 2, kRxIrqEnable = 8;
  static constexpr std::uint32_t kRxIrq = 2;
  std::uint32_t base_;
};

inline constexpr Uart kUart0{0x40004000u};

// --- CMSDK timer ---------------------------------------------------------------------------

class Timer {
 public:
  explicit constexpr Timer(std::uint32_t base) : base_(base) {}
  // Counts down from reload at 25 MHz and interrupts at zero, then reloads.
  void start(std::uint32_t reload_ticks) const {
    reg(base_ + kCtrl) = 0;
    reg(base_ + kReload) = reload_ticks;
    reg(base_ + kValue) = reload_ticks;
    reg(base_ + kCtrl) = kEnable | kIrqEnable;
  }
  void stop() const { reg(base_ + kCtrl) = 0; }
  // The next period's length (takes effect at the next reload).
  void set_reload(std::uint32_t reload_ticks) const { reg(base_ + kReload) = reload_ticks; }
  void clear_interrupt() const { reg(base_ + kIntClear) = 1; }
  std::uint32_t value() const { return reg(base_ + kValue); }
  std::uint32_t reload() const { return reg(base_ + kReload); }

 private:
  static constexpr std::uint32_t kCtrl = 0x0, kValue = 0x4, kReload = 0x8, kIntClear = 0xC;
  static constexpr std::uint32_t kEnable = 1, kIrqEnable = 8;
  std::uint32_t base_;
};

inline constexpr Timer kTimer0{0x40000000u};
inline constexpr Timer kTimer1{0x40001000u};

// --- stack ---------------------------------------------------------------------------------

inline constexpr std::uint32_t kStackPaint = 0x57ACC0DEu;

// Fills the unused stack below the current stack pointer (minus a margin) with a pattern.
inline void paint_stack() {
  std::uint32_t sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  for (volatile std::uint32_t* p = __stack_bottom; reinterpret_cast<std::uintptr_t>(p) + 256u < sp;
       ++p)
    *p = kStackPaint;
}
inline std::uint32_t stack_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(__stack_bottom));
}
// The deepest the stack has been since paint_stack() (bytes below the top).
inline std::uint32_t stack_bytes_used() {
  const volatile std::uint32_t* p = __stack_bottom;
  while (p < __stack_top && *p == kStackPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

}  // namespace ccge_fw::board
