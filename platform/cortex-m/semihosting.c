#include "ccge_fw/semihosting.h"

#include <stddef.h>

enum {
  SYS_WRITE0 = 0x04,
  SYS_EXIT = 0x18,
  SYS_EXIT_EXTENDED = 0x20,
  ADP_STOPPED_APPLICATION_EXIT = 0x20026,
  ADP_STOPPED_RUNTIME_ERROR_UNKNOWN = 0x20023
};

static uint32_t semihost(uint32_t op, const void* arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  /* "memory": the host reads the buffer r1 points to, so it must be written first. */
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void ccge_fw_write(const char* s) { semihost(SYS_WRITE0, s); }

/* Digits are produced backwards into the tail of buf; returns the first digit. */
static char* format_u32(char* end, uint32_t v) {
  *--end = '\0';
  do {
    *--end = (char)('0' + v % 10u);
    v /= 10u;
  } while (v != 0u);
  return end;
}

void ccge_fw_write_u32(uint32_t v) {
  char buf[11];
  ccge_fw_write(format_u32(buf + sizeof buf, v));
}

void ccge_fw_write_i32(int32_t v) {
  char buf[12];
  /* Negate in unsigned arithmetic so INT32_MIN works. */
  uint32_t mag = v < 0 ? 0u - (uint32_t)v : (uint32_t)v;
  char* p = format_u32(buf + sizeof buf, mag);
  if (v < 0) *--p = '-';
  ccge_fw_write(p);
}

void ccge_fw_write_u64(uint64_t v) {
  char buf[21];
  char* p = buf + sizeof buf;
  *--p = '\0';
  do {
    *--p = (char)('0' + (unsigned)(v % 10u));
    v /= 10u;
  } while (v != 0u);
  ccge_fw_write(p);
}

void ccge_fw_write_hex32(uint32_t v) {
  static const char digits[] = "0123456789abcdef";
  char buf[11];
  buf[0] = '0';
  buf[1] = 'x';
  for (int i = 0; i < 8; ++i) buf[2 + i] = digits[(v >> (28 - 4 * i)) & 0xFu];
  buf[10] = '\0';
  ccge_fw_write(buf);
}

void ccge_fw_write_f32(float v, unsigned decimals) {
  if (v != v) {
    ccge_fw_write("nan");
    return;
  }
  if (v < 0.0f) {
    ccge_fw_write("-");
    v = -v;
  }
  if (v >= 4294967296.0f) {
    ccge_fw_write("big");
    return;
  }
  if (decimals > 6u) decimals = 6u; /* beyond that a float has no digits left to show */
  uint32_t scale = 1u;
  for (unsigned i = 0; i < decimals; ++i) scale *= 10u;
  uint32_t ip = (uint32_t)v;
  uint32_t fp = (uint32_t)((v - (float)ip) * (float)scale + 0.5f);
  if (fp >= scale) { /* rounding carried into the integer part (0.9999 -> 1.000) */
    fp -= scale;
    ++ip;
  }
  char ibuf[11];
  char fbuf[8]; /* '.', up to 6 digits, NUL */
  char* p = fbuf + sizeof fbuf;
  *--p = '\0';
  for (unsigned i = 0; i < decimals; ++i) {
    *--p = (char)('0' + fp % 10u);
    fp /= 10u;
  }
  if (decimals > 0u) *--p = '.';
  ccge_fw_write(format_u32(ibuf + sizeof ibuf, ip));
  ccge_fw_write(p);
}

void ccge_fw_exit(int code) {
  if (code != 0) {
    ccge_fw_write("ccge_fw: exit code ");
    ccge_fw_write_i32(code);
    ccge_fw_write("\n");
  }
  const uint32_t block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)code};
  semihost(SYS_EXIT_EXTENDED, block);
  /* Only reached if the host lacks SYS_EXIT_EXTENDED: the plain 32-bit SYS_EXIT carries
   * no status, but a non-"application exit" reason still makes QEMU exit with 1. */
  semihost(SYS_EXIT, (const void*)(uintptr_t)(code == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                        : ADP_STOPPED_RUNTIME_ERROR_UNKNOWN));
  for (;;) {
  }
}
