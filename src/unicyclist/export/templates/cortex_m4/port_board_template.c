/* port_board_template.c: the hardware interface for a real STM32-class Cortex-M4F board.

   A TEMPLATE: it builds (make PORT=board_template) but drives nothing until its TODOs
   are filled in with your board's peripherals (register level or your vendor's HAL).
   Until then hal_read_sensors reports "not ready" and the motors are never driven.
   Set UC_LINK_SENSORS to 0 in uc_config.h (export with --board-sensors) so the main
   loop reads the board's own sensors at each tick instead of sensor frames.

   Sign and axis conventions (see uc_hal.h and docs/firmware.md): convert every sensor
   and every motor to them HERE, once, and check each sign by hand before power-on:
     theta  pitch, + frame leans forward            (IMU: angle about the axle axis)
     phi    roll, + leans to the right of heading   (IMU: angle about the forward axis)
     psi    heading, + turning left, NOT wrapped    (integrate the gyro's z rate, or unwrap)
     Omega  wheel spin, + rolling forward, TOTAL:   encoder rate (wheel vs frame) + theta_dot
     eta_dot turntable vs frame, + counter-clockwise seen from above (its encoder)
     Gamma_w > 0 drives Omega positive; Gamma_t > 0 turns the frame left (psi up) and
     the turntable right relative to it. Torques are at the motor shafts, N m: divide
     by the motor's torque constant for the current command of its driver.
   Rates in rad/s, angles in rad; the controller clamps each channel to its valid range
   (manifest.json, input_ranges) and flags it in the status bits. */
#include "uc_hal.h"

#define CORE_HZ 168000000u /* TODO: your core clock */

static volatile uint32_t systick_wraps;

void SysTick_Handler(void) { ++systick_wraps; }

void hal_init(void)
{
    /* TODO: clocks (PLL to CORE_HZ), the link USART (e.g. USART2 at 921600 8N1, RX
       interrupt into a ring buffer), the IMU (SPI/I2C), both encoders (timers in
       encoder mode), the two motor drivers (PWM + direction, or CAN), all disabled. */
    *(volatile uint32_t *)0xE000E014u = 0x00FFFFFFu; /* SysTick: free running */
    *(volatile uint32_t *)0xE000E018u = 0u;
    *(volatile uint32_t *)0xE000E010u = 0x7u;
}

uint64_t hal_ticks(void)
{
    uint32_t w, v, pending;
    do {
        w = systick_wraps;
        v = *(volatile uint32_t *)0xE000E018u;
        /* SysTick pending (ICSR.PENDSTSET): reloaded, the wrap not yet counted */
        pending = *(volatile uint32_t *)0xE000ED04u & (1u << 26);
    } while (w != systick_wraps);
    if (pending && v > 0x007FFFFFu) ++w; /* else the clock would step back one period */
    return ((uint64_t)w << 24) + (uint64_t)(0x00FFFFFFu - v);
}

uint32_t hal_tick_hz(void) { return CORE_HZ; }

int hal_serial_read(void)
{
    return -1; /* TODO: the next byte of the link USART's receive ring buffer */
}

void hal_serial_write(const uint8_t *data, size_t n)
{
    (void)data; /* TODO: the link USART (blocking, or a DMA transmit buffer) */
    (void)n;
}

void hal_log(const char *text)
{
    (void)text; /* TODO: a second UART, ITM/SWO, or nothing */
}

int hal_read_sensors(uc_inputs *in)
{
    /* TODO: read the IMU and both encoders, convert to the conventions above:
       in->Omega, in->theta_dot, in->theta, in->phi_dot, in->phi, in->psi_dot,
       in->psi, in->eta_dot. Return 1 when all are fresh. */
    (void)in;
    return 0;
}

void hal_write_torques(float gamma_w, float gamma_t)
{
    /* TODO: torque -> current (motor constant) -> driver command, with the drivers'
       own current limit set below the manifest's torque limits. 0, 0 disables them. */
    (void)gamma_w;
    (void)gamma_t;
}

void hal_idle(void) { __asm volatile("wfi"); }
