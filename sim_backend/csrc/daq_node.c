/* The DAQ node's firmware: see daq_node.h. */
#include <math.h>

#include "daq_node.h"
#include "joint_node.h" /* the node states and NMT commands */

void daq_init(struct daq_node *d, const struct daq_config *cfg)
{
    d->cfg = *cfg;
    d->state = NODE_BOOT;
    d->heartbeat_counter = 0;
    d->nmt_refused = 0;
}

int daq_boot(struct daq_node *d, uint8_t states[2])
{
    d->state = NODE_READY;
    states[0] = NODE_BOOT;
    states[1] = NODE_READY;
    return 2;
}

int daq_nmt(struct daq_node *d, uint8_t command, uint8_t states[2])
{
    uint8_t before = d->state;
    if (command == NMT_RESET) {
        return daq_boot(d, states);
    }
    if (command == NMT_ENABLE && (d->state == NODE_READY || d->state == NODE_OPERATIONAL)) {
        d->state = NODE_OPERATIONAL;
    } else if (command == NMT_DISABLE && d->state == NODE_OPERATIONAL) {
        d->state = NODE_READY;
    } else if (command != NMT_ENABLE && command != NMT_DISABLE) {
        d->nmt_refused++; /* brakes and drive faults are not the DAQ's business */
    }
    if (d->state == before) {
        return 0;
    }
    states[0] = d->state;
    return 1;
}

/* ChannelScale.code: the nearest code (half to even, as the default rounding mode does), at a rail
 * when beyond it */
static int32_t adc_code(const struct daq_config *c, double force, uint8_t *at_rail)
{
    double raw = nearbyint(force / c->newton_per_count);
    *at_rail = 1;
    if (raw <= c->min_code) {
        return c->min_code;
    }
    if (raw >= c->max_code) {
        return c->max_code;
    }
    *at_rail = 0;
    return (int32_t)raw;
}

int daq_sample(const struct daq_node *d, const double wrench[6], const double noise[12],
               int32_t codes[DAQ_CHANNELS], uint8_t saturated[DAQ_CHANNELS])
{
    const struct daq_config *c = &d->cfg;
    double top = c->cell_range;
    for (int i = 0; i < DAQ_CHANNELS; i++) {
        const double *r = c->forward[i];
        /* left to right, the order LoadCellChain.differential_forces sums in */
        double f = r[0] * wrench[0] + r[1] * wrench[1] + r[2] * wrench[2] + r[3] * wrench[3] +
                   r[4] * wrench[4] + r[5] * wrench[5];
        if (!isfinite(f)) {
            return -1;
        }
        double a = c->preload + 0.5 * f + c->offset_a[i] + noise[i];              /* the A cell */
        double b = c->preload + -0.5 * f + c->offset_b[i] + noise[DAQ_CHANNELS + i]; /* the B cell */
        double read_a = a < 0.0 ? 0.0 : a > top ? top : a; /* a cell reads only 0..cell_range */
        double read_b = b < 0.0 ? 0.0 : b > top ? top : b;
        uint8_t at_rail;
        codes[i] = adc_code(c, read_a - read_b, &at_rail);
        saturated[i] = at_rail || a <= 0.0 || a >= top || b <= 0.0 || b >= top; /* or a cell overloaded */
    }
    return 0;
}

void daq_frames(const struct daq_node *d, const int32_t codes[DAQ_CHANNELS],
                const uint8_t saturated[DAQ_CHANNELS], uint8_t sync_counter, struct uarm_daq_a_t *a,
                struct uarm_daq_b_t *b)
{
    (void)d;
    a->ch_1 = (int16_t)codes[0];
    a->ch_2 = (int16_t)codes[1];
    a->ch_3 = (int16_t)codes[2];
    a->sat_1 = saturated[0];
    a->sat_2 = saturated[1];
    a->sat_3 = saturated[2];
    a->counter = sync_counter;
    b->ch_4 = (int16_t)codes[3];
    b->ch_5 = (int16_t)codes[4];
    b->ch_6 = (int16_t)codes[5];
    b->sat_4 = saturated[3];
    b->sat_5 = saturated[4];
    b->sat_6 = saturated[5];
    b->counter = sync_counter;
}

uint8_t daq_next_heartbeat_counter(struct daq_node *d)
{
    return d->heartbeat_counter++;
}
