/* uc_hal.h: the hardware interface the firmware main loop uses. A port implements
   these functions for one board: port_mps2_an386.c (QEMU's Cortex-M4 machine) and
   port_board_template.c (a real STM32-class board; fill in its TODOs).

   Conventions (the controller's; a port converts its sensors and motors to them):
   - angles in rad, rates in rad/s, torques in N m at the motor shafts (before gears);
   - theta: pitch of the frame, positive when it leans forward (direction of travel);
   - phi: roll, positive when the robot leans to the right of its heading;
   - psi: heading (yaw), positive turning left (counter-clockwise seen from above),
     NOT wrapped to +-pi (unwrap the sensor's angle);
   - Omega: the wheel's TOTAL spin rate about its axle relative to the non-pitching
     axle frame, positive rolling forward; an encoder between frame and wheel reads
     Omega - theta_dot, so add the pitch rate to it;
   - eta_dot: turntable rate relative to the frame, positive counter-clockwise seen
     from above;
   - Gamma_w > 0 drives Omega positive (the reaction pitches the frame back);
     Gamma_t > 0 turns the frame positively (left, psi increasing) and the turntable
     negatively relative to the frame (the sign of the thesis's A.14 B matrix);
     both are motor-shaft torques, before the gears n_w and n_t.
   docs/firmware.md has a table and the checks to make before the first power-on. */
#ifndef UC_HAL_H
#define UC_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "unicyclist_controller.h"

void hal_init(void);
/* Monotonic time in core clock ticks (hal_tick_hz per second). */
uint64_t hal_ticks(void);
uint32_t hal_tick_hz(void);
/* Serial link: returns a received byte (0..255), or -1 when none is waiting. */
int hal_serial_read(void);
void hal_serial_write(const uint8_t *data, size_t n);
/* A line of text for a human (a log UART or semihosting); may do nothing. */
void hal_log(const char *text);
/* Board mode only (UC_LINK_SENSORS == 0): fill the eight measurements of *in from the
   board's sensors, in the conventions above; returns 0 when they are not ready. */
int hal_read_sensors(uc_inputs *in);
/* Apply the motor torques (N m, motor side); 0, 0 must switch the drives off. */
void hal_write_torques(float gamma_w, float gamma_t);
/* Sleep until the next interrupt (or return at once). */
void hal_idle(void);

#endif /* UC_HAL_H */
