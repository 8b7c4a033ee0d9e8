/* The C script on a Cortex-M under QEMU: a vector table, a reset handler
 * that copies .data, zeroes .bss and turns on the FPU (Cortex-M4F), and
 * output and exit status through Arm semihosting, as the Rust firmware's
 * cortex-m-semihosting does (the host's stdout, opened as ":tt"). */
#include <stdint.h>

#include "script.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;

int main(void);

static int semihost(int op, const void *arg) {
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

#define SYS_OPEN 0x01
#define SYS_WRITE 0x05
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023

static int stdout_handle = -1;

static void out(const char *bytes, size_t n) {
    if (stdout_handle < 0) {
        const uint32_t open[3] = {(uint32_t)":tt", 4 /* "w" */, 3};
        stdout_handle = semihost(SYS_OPEN, open);
    }
    const uint32_t write[3] = {(uint32_t)stdout_handle, (uint32_t)bytes, (uint32_t)n};
    (void)semihost(SYS_WRITE, write);
}

static void __attribute__((noreturn)) stop(int ok) {
    for (;;) (void)semihost(SYS_EXIT, (const void *)(ok ? ADP_STOPPED_APPLICATION_EXIT
                                                         : ADP_STOPPED_RUN_TIME_ERROR));
}

void Reset_Handler(void) {
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
#if defined(__ARM_FP)
    /* CP10 and CP11 full access: the hard-float code uses the FPU. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    stop(main() == 0);
}

static void Fault_Handler(void) {
    out("fault\n", 6);
    stop(0);
}

__attribute__((section(".vector_table"), used)) static const void *const vectors[16] = {
    &_estack,      Reset_Handler, Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, 0,             0,             0,             0,             Fault_Handler,
    Fault_Handler, 0,             Fault_Handler, Fault_Handler,
};

int main(void) { return script_main(out) == CPM_OK ? 0 : 1; }
