/* port_mps2_an386.c: the hardware interface on QEMU's mps2-an386 (Cortex-M4 at 25 MHz).

   Serial link: CMSDK APB UART0 at 0x40004000 (QEMU's first -serial), its receive
   interrupt (IRQ 0) waking the core from WFI. Log: UART1 at 0x40005000 (the second
   -serial). Time: SysTick on the core clock, interrupting every millisecond (so that
   WFI also wakes for the deadline), extended to 64 bits by counting them. Motors: the last torques are kept in
   hal_torques (there are none); sensors come over the link (UC_LINK_SENSORS 1). */
#include "uc_hal.h"

#define UART0_BASE 0x40004000u
#define UART1_BASE 0x40005000u
#define UART_DATA(b) (*(volatile uint32_t *)((b) + 0x000u))
#define UART_STATE(b) (*(volatile uint32_t *)((b) + 0x004u))
#define UART_CTRL(b) (*(volatile uint32_t *)((b) + 0x008u))
#define UART_INTCLEAR(b) (*(volatile uint32_t *)((b) + 0x00Cu))
#define UART_BAUDDIV(b) (*(volatile uint32_t *)((b) + 0x010u))
#define NVIC_ISER0 (*(volatile uint32_t *)0xE000E100u)
#define UART_TX_FULL 0x1u
#define UART_RX_FULL 0x2u

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define CORE_HZ 25000000u
#define SYST_PERIOD (CORE_HZ / 1000u) /* 1 ms */

static volatile uint32_t systick_wraps;
volatile float hal_torques[2];

void SysTick_Handler(void) { ++systick_wraps; }

/* UART0 receive: only wakes the core (the main loop reads the byte) */
void IRQ0_Handler(void) { UART_INTCLEAR(UART0_BASE) = 0x2u; }

static void uart_init(uint32_t base)
{
    UART_BAUDDIV(base) = 16u;
    UART_CTRL(base) = 0x3u; /* TX and RX enabled */
}

void hal_init(void)
{
    uart_init(UART0_BASE);
    uart_init(UART1_BASE);
    UART_CTRL(UART0_BASE) |= 0x8u; /* receive interrupt */
    NVIC_ISER0 = 0x1u;
    SYST_RVR = SYST_PERIOD - 1u;
    SYST_CVR = 0u;
    SYST_CSR = 0x7u; /* core clock, interrupt, enabled */
}

/* SysTick's interrupt pending bit: the counter has reloaded but SysTick_Handler has not
   yet counted the wrap (another interrupt is running, or interrupts are masked). */
#define SCB_ICSR (*(volatile uint32_t *)0xE000ED04u)
#define ICSR_PENDSTSET (1u << 26)

uint64_t hal_ticks(void)
{
    uint32_t w, v, pending;
    do {
        w = systick_wraps;
        v = SYST_CVR;
        pending = SCB_ICSR & ICSR_PENDSTSET;
    } while (w != systick_wraps);
    /* a reload not yet counted: without this the clock steps back one period, and a
       deadline check reads the negative difference as a huge wait */
    if (pending && v > SYST_PERIOD / 2u) ++w;
    return (uint64_t)w * SYST_PERIOD + (uint64_t)(SYST_PERIOD - 1u - v);
}

uint32_t hal_tick_hz(void) { return CORE_HZ; }

int hal_serial_read(void)
{
    if (UART_STATE(UART0_BASE) & UART_RX_FULL) {
        return (int)(UART_DATA(UART0_BASE) & 0xFFu);
    }
    return -1;
}

void hal_serial_write(const uint8_t *data, size_t n)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        while (UART_STATE(UART0_BASE) & UART_TX_FULL) {
        }
        UART_DATA(UART0_BASE) = data[i];
    }
}

void hal_log(const char *text)
{
    while (*text) {
        while (UART_STATE(UART1_BASE) & UART_TX_FULL) {
        }
        UART_DATA(UART1_BASE) = (uint8_t)*text++;
    }
    UART_DATA(UART1_BASE) = '\n';
}

int hal_read_sensors(uc_inputs *in)
{
    (void)in;
    return 0; /* the emulated board has no sensors: they come over the link */
}

void hal_write_torques(float gamma_w, float gamma_t)
{
    hal_torques[0] = gamma_w;
    hal_torques[1] = gamma_t;
}

void hal_idle(void) { __asm volatile("wfi"); }
