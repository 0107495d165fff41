/* The simulated rig's SYNC cycle: see sim_cycle.h. */
#include <string.h>

#include "sim_cycle.h"

static struct sim_frame *next_frame(struct sim_frames *out, uint32_t id, uint8_t len)
{
    struct sim_frame *f = &out->f[out->n++];
    f->id = id;
    f->len = len;
    return f;
}

void sim_heartbeat(struct sim_frames *out, uint8_t node_id, uint8_t state, uint8_t counter, uint8_t boot)
{
    struct uarm_heartbeat_t hb = {.state = state, .counter = counter, .boot = boot};
    struct sim_frame *f = next_frame(out, UARM_HEARTBEAT_FRAME_ID + node_id, UARM_HEARTBEAT_LENGTH);
    uarm_heartbeat_pack(f->data, &hb, sizeof f->data);
}

/* SimRig._step_plant: a braked joint locks the one-DOF arm on the rule */
static int step_plant(struct sim_rig *r)
{
    int braked = 0;
    for (int i = 0; i < SIM_JOINTS; i++) {
        braked |= r->joints[i].brake;
    }
    if (braked) {
        if (!r->held) { /* the brakes bite: the arm stops where it is */
            r->held = 1;
            r->held_q1 = r->plant.q1;
        }
        /* at rest at the held angle; time goes on (the plant's own reset, then its clock set forward) */
        if (plant_reset(&r->plant, &r->params, r->held_q1, 0.0, 0.0) != 0) {
            return SIM_PLANT;
        }
        plant_set_time(&r->plant, r->syncs * r->period + r->period);
        return SIM_OK;
    }
    r->held = 0;
    double tau[SIM_JOINTS];
    for (int i = 0; i < SIM_JOINTS; i++) {
        tau[i] = r->joints[i].torque;
    }
    return plant_step(&r->plant, tau, r->period) == 0 ? SIM_OK : SIM_PLANT;
}

int sim_sync(struct sim_rig *r, uint8_t counter, struct sim_frames *out)
{
    static const double no_wrench[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    const double *state;
    out->n = 0;
    int status = step_plant(r);
    if (status != SIM_OK) {
        return status;
    }
    r->syncs += 1;
    r->last_counter = counter;
    if (plant_state(&r->plant, &state) != 0) {
        return SIM_PLANT;
    }
    for (int i = 0; i < SIM_JOINTS; i++) {
        struct joint_node *j = &r->joints[i];
        uint8_t node = j->cfg.node_id;
        if (joint_tick(j)) { /* the watchdog: FAULT(code, periods counted), then HEARTBEAT(fault) */
            int64_t periods = j->periods_without_command;
            struct uarm_fault_t fault = {
                .fault_code = j->fault_code,
                .detail = (uint16_t)(periods < (int64_t)r->detail_max ? periods : (int64_t)r->detail_max),
                .node_state = NODE_FAULT,
            };
            struct sim_frame *f = next_frame(out, UARM_FAULT_FRAME_ID + node, UARM_FAULT_LENGTH);
            uarm_fault_pack(f->data, &fault, sizeof f->data);
            sim_heartbeat(out, node, NODE_FAULT, joint_next_heartbeat_counter(j), r->boot);
        }
        int64_t counts;
        if (joint_counts(j, state[i], &counts) != 0) {
            return SIM_ENCODER;
        }
        struct uarm_enc_state_t enc;
        joint_enc_state(j, counts, r->count_bits, counter, &enc);
        struct sim_frame *f = next_frame(out, UARM_ENC_STATE_FRAME_ID + node, UARM_ENC_STATE_LENGTH);
        uarm_enc_state_pack(f->data, &enc, sizeof f->data);
    }
    /* a braked arm: the brakes take the load, the sensor sees none */
    const double *wrench = r->held ? no_wrench : &state[11];
    int32_t codes[DAQ_CHANNELS];
    uint8_t saturated[DAQ_CHANNELS];
    int external = r->io.external_daq != NULL ? r->io.external_daq(r->io.ctx, wrench, codes, saturated) : 0;
    if (external < 0) {
        return SIM_DAQ;
    }
    if (!external) {
        const double *noise = r->io.next_noise(r->io.ctx);
        if (noise == NULL) {
            return SIM_NOISE;
        }
        if (daq_sample(&r->daq, wrench, noise, codes, saturated) != 0) {
            return SIM_DAQ;
        }
    }
    struct uarm_daq_a_t a;
    struct uarm_daq_b_t b;
    uint8_t node = r->daq.cfg.node_id;
    daq_frames(&r->daq, codes, saturated, counter, &a, &b);
    uarm_daq_a_pack(next_frame(out, UARM_DAQ_A_FRAME_ID + node, UARM_DAQ_A_LENGTH)->data, &a, 8);
    uarm_daq_b_pack(next_frame(out, UARM_DAQ_B_FRAME_ID + node, UARM_DAQ_B_LENGTH)->data, &b, 8);
    if (r->syncs % r->heartbeat_every == 0) { /* the periodic heartbeats: joints, then the DAQ */
        for (int i = 0; i < SIM_JOINTS; i++) {
            struct joint_node *j = &r->joints[i];
            sim_heartbeat(out, j->cfg.node_id, j->state, joint_next_heartbeat_counter(j), r->boot);
        }
        sim_heartbeat(out, node, r->daq.state, daq_next_heartbeat_counter(&r->daq), r->boot);
    }
    return SIM_OK;
}

int sim_torque(struct sim_rig *r, const struct uarm_torque_cmd_t *cmd)
{
    int fresh = r->last_counter >= 0 && cmd->counter == r->last_counter;
    joint_command(&r->joints[0], uarm_torque_cmd_torque_1_decode(cmd->torque_1), fresh);
    joint_command(&r->joints[1], uarm_torque_cmd_torque_2_decode(cmd->torque_2), fresh);
    joint_command(&r->joints[2], uarm_torque_cmd_torque_3_decode(cmd->torque_3), fresh);
    return fresh;
}
