/* Per-channel limit state machine of spec 4.2: check (pure) and advance, for validator and guard.
 */
#include "sma/limits.h"

#define SAT_MAX 0xFFFFFFFEu /* on_run and need_cool saturate here, one below COOL */

static uint32_t sat32(uint64_t v, uint32_t max) { return v > max ? max : (uint32_t)v; }

void sma_limits_reset(sma_limits_state *s, const sma_table *t) {
  uint32_t c;
  for (c = 0; c < SMA_MAX_CHANNELS; c++) {
    sma_chan_state *cs = &s->ch[c];
    cs->on_run = 0;
    cs->off_run = SMA_COOL;
    cs->need_cool = 0;
    cs->level = 0;
    cs->heat = 0;
    cs->thermal_hold = 0;
    if (c < t->channel_count) {
      cs->level = t->coil_types[t->channel_type[c]].budget_burst_ticks * 1000u;
    }
  }
}

uint32_t sma_duty_hi_ticks(const sma_table *t, uint16_t duty_pm) {
  return (uint32_t)((uint64_t)t->pwm_period_ticks * duty_pm / 1000u);
}

/* Budget after this period's refill: min(burst*1000, level + P*sustain), in milli-ticks. */
static uint64_t refilled_level(const sma_chan_state *cs, const sma_coil_type *ct, uint32_t p) {
  const uint64_t cap = (uint64_t)ct->budget_burst_ticks * 1000u;
  const uint64_t lv = (uint64_t)cs->level + (uint64_t)p * ct->budget_sustain_pm;
  return lv < cap ? lv : cap;
}

/* heat - ((heat*q16) >> 16) + floor(gain*hi/P), all in 64 bits. */
static uint64_t next_heat(const sma_chan_state *cs, const sma_coil_type *ct, uint32_t p,
                          uint32_t hi) {
  const uint64_t h = cs->heat;
  return h - ((h * ct->heat_cool_q16) >> 16) + (uint64_t)ct->heat_gain_mk * hi / p;
}

static int is_hold(sma_err e) {
  return e == SMA_E_COOLDOWN || e == SMA_E_BUDGET || e == SMA_E_THERMAL;
}

/* First breach of one channel with d > 0, checks 1-5 of spec 4.2 in order. */
static sma_err check_channel(const sma_chan_state *cs, const sma_coil_type *ct, uint32_t p,
                             uint16_t d) {
  const uint32_t hi = (uint32_t)((uint64_t)p * d / 1000u);
  if (d > ct->max_duty_pm) return SMA_E_DUTY;
  if (cs->on_run == 0u && cs->off_run < cs->need_cool) return SMA_E_COOLDOWN;
  if ((uint64_t)cs->on_run + p > ct->max_on_ticks) return SMA_E_ON_TIME;
  if ((uint64_t)hi * 1000u > refilled_level(cs, ct, p)) return SMA_E_BUDGET;
  /* A thermal hold (run time only) keeps the channel off until it has cooled to resume. */
  if (cs->thermal_hold != 0u || next_heat(cs, ct, p, hi) > ct->heat_limit_mk) {
    return SMA_E_THERMAL;
  }
  return SMA_OK;
}

sma_limits_verdict sma_limits_check(const sma_limits_state *s, const sma_table *t,
                                    const uint16_t *duty_pm) {
  sma_limits_verdict v;
  uint32_t c;
  uint32_t on = 0;
  uint32_t on_mask = 0;
  const uint32_t p = t->pwm_period_ticks;
  v.code = SMA_OK;
  v.channel = -1;
  v.held_mask = 0;
  v.fault_mask = 0;
  v.fault_code = SMA_OK;
  v.fault_channel = -1;
  for (c = 0; c < SMA_MAX_CHANNELS; c++) v.chan_code[c] = (uint8_t)SMA_OK;
  for (c = 0; c < t->channel_count; c++) {
    sma_err e;
    if (duty_pm[c] == 0u) continue;
    on++;
    on_mask |= (uint32_t)1u << c;
    e = check_channel(&s->ch[c], &t->coil_types[t->channel_type[c]], p, duty_pm[c]);
    if (e == SMA_OK) continue;
    v.chan_code[c] = (uint8_t)e;
    if (v.code == SMA_OK) {
      v.code = e;
      v.channel = (int32_t)c;
    }
    if (is_hold(e)) {
      v.held_mask |= (uint32_t)1u << c;
    } else {
      v.fault_mask |= (uint32_t)1u << c;
      if (v.fault_code == SMA_OK) {
        v.fault_code = e;
        v.fault_channel = (int32_t)c;
      }
    }
  }
  if (on > t->max_channels_on) {
    /* Counted over proposed duties: the supply budget is a property of the schedule. */
    if (v.code == SMA_OK) v.code = SMA_E_CHANNELS_ON;
    if (v.fault_code == SMA_OK) v.fault_code = SMA_E_CHANNELS_ON;
    v.fault_mask |= on_mask;
  }
  return v;
}

/* One period of spec 4.2's update; `hold_mask` channels enter a thermal hold (run time). */
static void advance_masked(sma_limits_state *s, const sma_table *t, const uint16_t *driven_pm,
                           uint32_t hold_mask) {
  const uint32_t p = t->pwm_period_ticks;
  uint32_t c;
  for (c = 0; c < t->channel_count; c++) {
    sma_chan_state *cs = &s->ch[c];
    const sma_coil_type *ct = &t->coil_types[t->channel_type[c]];
    const uint16_t d = driven_pm[c];
    const uint32_t hi = (uint32_t)((uint64_t)p * d / 1000u);
    const uint64_t refilled = refilled_level(cs, ct, p);
    const uint64_t spent = (uint64_t)hi * 1000u;
    /* A checked period never overdraws; clamp only so unchecked input cannot wrap. */
    cs->level = refilled > spent ? (uint32_t)(refilled - spent) : 0u;
    cs->heat = sat32(next_heat(cs, ct, p, hi), 0xFFFFFFFFu);
    if (d > 0u) {
      cs->on_run = sat32((uint64_t)cs->on_run + p, SAT_MAX);
      cs->off_run = SMA_COOL;
      cs->need_cool = 0;
    } else {
      if (cs->on_run > 0u) {
        cs->need_cool = sat32(
            (uint64_t)ct->cooldown_base_ticks + (uint64_t)cs->on_run * ct->cooldown_pm / 1000u,
            SAT_MAX);
        cs->on_run = 0;
        cs->off_run = 0;
      }
      if (cs->off_run != SMA_COOL) {
        const uint64_t off = (uint64_t)cs->off_run + p;
        if (off >= cs->need_cool) {
          cs->off_run = SMA_COOL;
          cs->need_cool = 0;
        } else {
          cs->off_run = (uint32_t)off; /* < need_cool <= SAT_MAX, so it fits */
        }
      }
    }
    if ((hold_mask >> c) & 1u) cs->thermal_hold = 1;
    if (cs->thermal_hold != 0u && cs->heat <= ct->heat_resume_mk) cs->thermal_hold = 0;
  }
}

void sma_limits_advance(sma_limits_state *s, const sma_table *t, const uint16_t *driven_pm) {
  advance_masked(s, t, driven_pm, 0);
}

sma_limits_verdict sma_limits_step(sma_limits_state *s, const sma_table *t,
                                   const uint16_t *proposed_pm, uint16_t *driven_pm) {
  const sma_limits_verdict v = sma_limits_check(s, t, proposed_pm);
  uint32_t hold = 0;
  uint32_t c;
  for (c = 0; c < t->channel_count; c++) {
    const int held = (v.held_mask >> c) & 1u;
    driven_pm[c] = (v.fault_mask != 0u || held) ? 0u : proposed_pm[c];
    if (v.chan_code[c] == (uint8_t)SMA_E_THERMAL) hold |= (uint32_t)1u << c;
  }
  /* On a fault every channel is off this period; thermal holds still start so they persist. */
  advance_masked(s, t, driven_pm, hold);
  return v;
}
