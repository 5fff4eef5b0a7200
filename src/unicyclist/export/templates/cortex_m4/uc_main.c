/* uc_main.c: the firmware's main loop around the generated controller.

   Link mode (UC_LINK_SENSORS 1, the QEMU port and hardware-in-the-loop rides): the
   host sends one sensor frame per sample, seq = sample index k; the firmware runs
   uc_step at t = k T and answers with one command frame of the same seq. Board mode
   (UC_LINK_SENSORS 0): a tick every T reads the board's own sensors (hal_read_sensors);
   the link carries parameters, mode, stop and telemetry, and each command frame is
   sent as telemetry.

   Safety (both modes): a sample without a good sensor frame by the deadline (link
   mode), a corrupted, stale or future frame, are counted; the last safe command is
   held for at most UC_HOLD_SAMPLES samples, then the motors are cut (zero torque),
   the reason is logged and sent in every command frame until a mode frame re-arms. */
#include <string.h>

#include "uc_config.h"
#include "uc_hal.h"
#include "uc_protocol.h"
#include "unicyclist_controller.h"

typedef struct {
    uint32_t received, accepted, dropped, future, stale, missed, held, cuts, last_status;
} uc_counters;

static uc_state state;
static uc_receiver rx;
static uc_counters cnt;
static int running;             /* mode 1 */
static int cut;                 /* motors cut until re-armed */
static uint8_t cut_reason = UC_REASON_IDLE;
static uint8_t last_error = UC_REASON_NO_FRAME;
static int have_last;           /* a sensor frame accepted since arming */
static uint32_t last_seq;       /* seq of the last accepted sensor frame */
static uint32_t next_seq;       /* the sample the firmware expects next */
static uint32_t hold_count;     /* consecutive samples held */
static uint32_t hold_limit = UC_HOLD_SAMPLES;
static uint32_t deadline_ms = UC_DEADLINE_MS;
static float torque_scale = 1.0f;
static float last_cmd[2];
#if !UC_LINK_SENSORS
static float host_cmd[2] = {UC_DEFAULT_OMEGA_C, 0.0f};
#endif
static uint32_t last_ticks_used;
static uint64_t last_event;

static void send(uint8_t type, uint32_t seq, const uint8_t *payload, size_t n)
{
    uint8_t wire[UC_MAX_WIRE + 1];
    size_t len = uc_frame_encode(type, seq, payload, n, wire);
    hal_serial_write(wire, len);
}

static void send_command(uint32_t seq, const float *tq, uint32_t status, uint8_t safety,
                         uint8_t reason)
{
    uint8_t p[18];
    uc_put_f32(p, tq[0]);
    uc_put_f32(p + 4, tq[1]);
    uc_put_u32(p + 8, status);
    uc_put_u32(p + 12, last_ticks_used);
    p[16] = safety;
    p[17] = reason;
    send(UC_MSG_COMMAND, seq, p, sizeof p);
}

static void send_telemetry(uint32_t seq)
{
    uint32_t v[11];
    uint8_t p[44];
    int i;
    v[0] = cnt.received;
    v[1] = cnt.accepted;
    v[2] = rx.crc_errors;
    v[3] = rx.malformed;
    v[4] = cnt.dropped;
    v[5] = cnt.future;
    v[6] = cnt.stale;
    v[7] = cnt.missed;
    v[8] = cnt.held;
    v[9] = cnt.cuts;
    v[10] = cnt.last_status;
    for (i = 0; i < 11; ++i) {
        uc_put_u32(p + 4 * i, v[i]);
    }
    send(UC_MSG_TELEMETRY, seq, p, sizeof p);
}

static void send_log(uint32_t seq, const char *text)
{
    size_t n = strlen(text);
    if (n > 80u) {
        n = 80u;
    }
    send(UC_MSG_LOG, seq, (const uint8_t *)text, n);
    hal_log(text);
}

static const char *reason_text(uint8_t reason)
{
    switch (reason) {
    case UC_REASON_NO_FRAME: return "motors cut: no sensor frame by the deadline";
    case UC_REASON_CORRUPT: return "motors cut: corrupted frames (CRC or framing)";
    case UC_REASON_FUTURE: return "motors cut: frames from the future (sequence jump)";
    case UC_REASON_STOP: return "motors cut: stop commanded";
    case UC_REASON_STALE: return "motors cut: stale frames (sequence not newer)";
    default: return "motors cut: idle";
    }
}

static void cut_motors(uint32_t seq, uint8_t reason)
{
    static const float zero[2] = {0.0f, 0.0f};
    hal_write_torques(0.0f, 0.0f);
    last_cmd[0] = last_cmd[1] = 0.0f;
    if (!cut) {
        ++cnt.cuts;
        cut = 1;
        cut_reason = reason;
        send_log(seq, reason_text(reason));
    }
    send_command(seq, zero, cnt.last_status, UC_SAFE_CUT, cut_reason);
}

static void arm(uint32_t first_seq)
{
    uc_init(&state);
    running = 1;
    cut = 0;
    cut_reason = UC_REASON_NONE;
    have_last = 0;
    next_seq = first_seq;
    hold_count = 0;
    last_cmd[0] = last_cmd[1] = 0.0f;
    last_event = hal_ticks();
}

static void control(uint32_t seq, const uc_inputs *in)
{
    uc_outputs out;
    uint64_t t0 = hal_ticks();
    /* t = k T in double, as the host computes it, then rounded to uc_real */
    uint32_t status = uc_step(&state, (uc_real)((double)seq * UC_SAMPLE_PERIOD_S), in, &out);
    last_ticks_used = (uint32_t)(hal_ticks() - t0);
    last_cmd[0] = (float)out.Gamma_w * torque_scale;
    last_cmd[1] = (float)out.Gamma_t * torque_scale;
    hal_write_torques(last_cmd[0], last_cmd[1]);
    cnt.last_status = status;
    hold_count = 0;
    last_error = UC_REASON_NO_FRAME;
    send_command(seq, last_cmd, status, UC_SAFE_OK, UC_REASON_NONE);
}

static void on_sensor(const uc_frame *f)
{
    uc_inputs in;
    ++cnt.received;
    if (!running || cut) {
        cut_motors(f->seq, cut ? cut_reason : UC_REASON_IDLE);
        return;
    }
    if (f->length != 40u) {
        ++rx.malformed;
        last_error = UC_REASON_CORRUPT;
        return;
    }
    if (have_last ? f->seq <= last_seq : f->seq < next_seq - hold_count) {
        ++cnt.stale;
        last_error = UC_REASON_STALE;
        return;
    }
    if (f->seq > next_seq + hold_limit) {
        ++cnt.future; /* beyond the hold window after the sample expected */
        last_error = UC_REASON_FUTURE;
        return;
    }
    if (have_last) {
        cnt.dropped += f->seq - last_seq - 1u;
    } else {
        cnt.dropped += f->seq - (next_seq - hold_count);
    }
    ++cnt.accepted;
    have_last = 1;
    last_seq = f->seq;
    next_seq = f->seq + 1u;
    last_event = hal_ticks();
#if UC_LINK_SENSORS
    {
        in.Omega = (uc_real)uc_get_f32(f->payload + 0);
        in.theta_dot = (uc_real)uc_get_f32(f->payload + 4);
        in.theta = (uc_real)uc_get_f32(f->payload + 8);
        in.phi_dot = (uc_real)uc_get_f32(f->payload + 12);
        in.phi = (uc_real)uc_get_f32(f->payload + 16);
        in.psi_dot = (uc_real)uc_get_f32(f->payload + 20);
        in.psi = (uc_real)uc_get_f32(f->payload + 24);
        in.eta_dot = (uc_real)uc_get_f32(f->payload + 28);
    }
    in.Omega_c = (uc_real)uc_get_f32(f->payload + 32);
    in.psi_c = (uc_real)uc_get_f32(f->payload + 36);
    control(f->seq, &in);
#else
    (void)in;
    hold_count = 0;
    last_error = UC_REASON_NO_FRAME;
    host_cmd[0] = uc_get_f32(f->payload + 32); /* the link carries the commands only */
    host_cmd[1] = uc_get_f32(f->payload + 36);
#endif
}

#if !UC_LINK_SENSORS
/* Board mode: one sample of the fixed-rate loop, on the board's own sensors. */
static void board_sample(uint32_t k)
{
    uc_inputs in;
    if (!hal_read_sensors(&in)) {
        ++cnt.missed;
        cut_motors(k, UC_REASON_NO_FRAME); /* no fresh sensors: never run blind */
        return;
    }
    in.Omega_c = (uc_real)host_cmd[0];
    in.psi_c = (uc_real)host_cmd[1];
    control(k, &in); /* the command frame doubles as telemetry */
}
#endif

static void param_value(uint32_t seq, uint16_t index)
{
    uint8_t p[6];
    float v;
    switch (index) {
    case 0: v = (float)UC_PROTOCOL_VERSION; break;
    case 1: v = (float)UC_SAMPLE_PERIOD_S; break;
    case 2: v = (float)hold_limit; break;
    case 3: v = (float)deadline_ms; break;
    case 4: v = torque_scale; break;
    case 5: v = (float)UC_TORQUE_LIMIT_W; break;
    case 6: v = (float)UC_TORQUE_LIMIT_T; break;
    default: {
        uint8_t n[2] = {UC_MSG_PARAM_READ, 1u};
        send(UC_MSG_NACK, seq, n, 2);
        return;
    }
    }
    uc_put_u16(p, index);
    uc_put_f32(p + 2, v);
    send(UC_MSG_PARAM_VALUE, seq, p, sizeof p);
}

static void param_write(uint32_t seq, uint16_t index, float v)
{
    int ok = v == v; /* not NaN */
    if (ok && index == 2 && v >= 0.0f && v <= 1000.0f) {
        hold_limit = (uint32_t)v;
    } else if (ok && index == 3 && v >= 1.0f && v <= 60000.0f) {
        deadline_ms = (uint32_t)v;
    } else if (ok && index == 4 && v >= 0.0f && v <= 1.0f) {
        torque_scale = v;
    } else {
        uint8_t n[2] = {UC_MSG_PARAM_WRITE, (uint8_t)(index <= 6 ? 2u : 1u)};
        send(UC_MSG_NACK, seq, n, 2); /* 1: no such parameter, 2: read-only or range */
        return;
    }
    param_value(seq, index);
}

static void on_frame(const uc_frame *f)
{
    switch (f->type) {
    case UC_MSG_SENSOR: on_sensor(f); break;
    case UC_MSG_PARAM_READ:
        if (f->length == 2u) {
            param_value(f->seq, uc_get_u16(f->payload));
        }
        break;
    case UC_MSG_PARAM_WRITE:
        if (f->length == 6u) {
            param_write(f->seq, uc_get_u16(f->payload), uc_get_f32(f->payload + 2));
        }
        break;
    case UC_MSG_MODE:
        if (f->length == 1u && f->payload[0] == 1u) {
            arm(f->seq);
            send_telemetry(f->seq);
        } else {
            running = 0;
            cut_motors(f->seq, UC_REASON_IDLE);
        }
        break;
    case UC_MSG_STOP: cut_motors(f->seq, UC_REASON_STOP); break;
    case UC_MSG_TELEMETRY_REQUEST: send_telemetry(f->seq); break;
    default: {
        uint8_t n[2] = {f->type, 3u}; /* 3: not a message the firmware takes */
        send(UC_MSG_NACK, f->seq, n, 2);
    }
    }
}

static void on_deadline(void)
{
    uint32_t seq = next_seq++;
    ++cnt.missed;
    if (hold_count < hold_limit) {
        ++hold_count;
        ++cnt.held;
        if (!UC_LINK_SENSORS) {
            return; /* board mode: the host's last commands are kept meanwhile */
        }
        hal_write_torques(last_cmd[0], last_cmd[1]);
        send_command(seq, last_cmd, cnt.last_status, UC_SAFE_HOLDING, last_error);
    } else {
        cut_motors(seq, last_error);
    }
}

int main(void)
{
    uc_frame frame;
    uint32_t crc0 = 0, bad0 = 0;
#if !UC_LINK_SENSORS
    uint32_t k = 0;
    uint64_t next_tick = 0;
    const uint64_t period = (uint64_t)((double)hal_tick_hz() * UC_SAMPLE_PERIOD_S + 0.5);
#endif
    hal_init();
    uc_receiver_init(&rx);
    uc_init(&state);
    hal_write_torques(0.0f, 0.0f);
    hal_log("unicyclist firmware " UC_FIRMWARE_ID ": waiting for a mode frame");
    for (;;) {
        int b = hal_serial_read();
        if (b >= 0) {
            if (uc_receiver_feed(&rx, (uint8_t)b, &frame)) {
                on_frame(&frame);
            } else if (rx.crc_errors != crc0 || rx.malformed != bad0) {
                last_error = UC_REASON_CORRUPT;
            }
            crc0 = rx.crc_errors;
            bad0 = rx.malformed;
            continue;
        }
        if (running && !cut) {
            uint64_t now = hal_ticks();
            uint64_t limit = (uint64_t)deadline_ms * (hal_tick_hz() / 1000u);
            if (now - last_event > limit) {
                last_event = now;
                on_deadline();
            }
#if !UC_LINK_SENSORS
            if (next_tick == 0 || now >= next_tick) { /* the fixed-rate tick */
                next_tick = (next_tick == 0 ? now : next_tick) + period;
                board_sample(k++);
            }
#endif
        }
        hal_idle();
    }
}
