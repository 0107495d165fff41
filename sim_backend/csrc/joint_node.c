/* One joint node's firmware: see joint_node.h. */
#include <math.h>

#include "joint_node.h"

static void power_up(struct joint_node *j)
{
    j->state = NODE_BOOT;
    j->enabled = 0;
    j->brake = 1;
    j->torque = 0.0;
    j->watchdog_tripped = 0;
    j->fault_code = FAULT_NONE;
    j->periods_without_command = 0;
}

void joint_init(struct joint_node *j, const struct joint_config *cfg)
{
    j->cfg = *cfg;
    j->heartbeat_counter = 0;
    j->counters = (struct joint_counters){0, 0, 0, 0, 0, 0};
    power_up(j);
}

int joint_boot(struct joint_node *j, uint8_t states[2])
{
    power_up(j);
    j->state = NODE_READY;
    states[0] = NODE_BOOT;
    states[1] = NODE_READY;
    return 2;
}

int joint_drives(const struct joint_node *j)
{
    return j->state == NODE_OPERATIONAL && !j->brake;
}

int joint_nmt(struct joint_node *j, uint8_t command, uint8_t states[2])
{
    uint8_t before = j->state;
    switch (command) {
    case NMT_RESET:
        return joint_boot(j, states);
    case NMT_ENABLE:
        if (j->state != NODE_READY && j->state != NODE_OPERATIONAL) {
            j->counters.nmt_refused++;
            return 0;
        }
        j->enabled = 1;
        j->state = NODE_OPERATIONAL;
        j->periods_without_command = 0;
        break;
    case NMT_DISABLE:
        j->enabled = 0;
        j->torque = 0.0;
        if (j->state == NODE_OPERATIONAL) {
            j->state = NODE_READY;
        }
        break;
    case NMT_BRAKE_ON:
        j->brake = 1;
        j->torque = 0.0; /* a drive does not push against its own brake */
        break;
    case NMT_BRAKE_OFF:
        if (j->state == NODE_FAULT) {
            j->counters.nmt_refused++; /* a faulted drive keeps the arm held */
            return 0;
        }
        j->brake = 0;
        j->periods_without_command = 0;
        break;
    case NMT_CLEAR_FAULT:
        if (j->state != NODE_FAULT) {
            return 0;
        }
        j->state = NODE_READY;
        j->watchdog_tripped = 0;
        j->fault_code = FAULT_NONE;
        break;
    default:
        j->counters.nmt_refused++;
        return 0;
    }
    if (j->state == before) {
        return 0;
    }
    states[0] = j->state;
    return 1;
}

void joint_command(struct joint_node *j, double torque, int fresh)
{
    if (!fresh) {
        j->counters.stale++;
        return;
    }
    if (!joint_drives(j) || !isfinite(torque)) {
        j->counters.refused++;
        return;
    }
    if (fabs(torque) > j->cfg.torque_limit) {
        j->counters.clamped++;
        torque = copysign(j->cfg.torque_limit, torque);
    }
    j->torque = torque;
    j->counters.applied++;
    j->periods_without_command = 0;
}

void joint_trip(struct joint_node *j, uint8_t code)
{
    j->state = NODE_FAULT;
    j->enabled = 0;
    j->brake = 1;
    j->torque = 0.0;
    j->fault_code = code;
    if (code == FAULT_WATCHDOG) {
        j->watchdog_tripped = 1;
        j->counters.watchdog_trips++;
    }
}

int joint_tick(struct joint_node *j)
{
    if (!joint_drives(j)) {
        return 0;
    }
    j->periods_without_command++;
    if (j->periods_without_command >= j->cfg.watchdog_periods) {
        joint_trip(j, FAULT_WATCHDOG);
        return 1;
    }
    return 0;
}

int joint_counts(const struct joint_node *j, double q, int64_t *counts)
{
    double edges = floor((q - j->cfg.zero_offset) / (j->cfg.sign * j->cfg.rad_per_count) + 1e-9);
    if (!(fabs(edges) < 9.0e15)) { /* beyond an exact integer count: not an angle a joint reaches */
        return -1;
    }
    *counts = (int64_t)edges;
    return 0;
}

void joint_enc_state(const struct joint_node *j, int64_t counts, int count_bits, uint8_t sync_counter,
                     struct uarm_enc_state_t *msg)
{
    int64_t mod = (int64_t)1 << count_bits;
    int64_t raw = counts % mod; /* the low bits of the count, read as two's complement */
    if (raw < 0) {
        raw += mod;
    }
    if (raw >= mod >> 1) {
        raw -= mod;
    }
    msg->count = (int32_t)raw;
    msg->enabled = j->enabled;
    msg->brake_engaged = j->brake;
    msg->fault = j->state == NODE_FAULT;
    msg->watchdog_tripped = j->watchdog_tripped;
    msg->counter = sync_counter;
}

uint8_t joint_next_heartbeat_counter(struct joint_node *j)
{
    return j->heartbeat_counter++;
}
