/* The lane kernel's driver: every running jump of a batch to its end, in one call.

   Included by tmpopt/numerics/batch/lane_code.py after the generated lane functions
   (jump_attempt, jump_flags, jump_event_times, jump_kink_times, jump_illinois,
   jump_state_at, jump_cut_point, jump_resolve:
   each void f(const double** arg, double** res, long n) over n jumps, n a multiple of W,
   entry e of an argument for jump j at arg[i][e * n + j]) and the layout's defines: NC
   carry entries, NKC constants, NX states, NE events, NK kinks, NG = NE + NK, the carry's
   entries G_AT (the event vector), STOP and PHASE, STEP entries of an attempt's step,
   the stop code RUNNING and the ways on EVENTFUL and CUT.

   The running jumps stay gathered in one block; each round attempts their steps (up to
   the attempt function's own repeat of plain steps); the jumps whose step crossed events
   or a kink are gathered again and resolved together, their crossings located on the
   steps' continuous extensions (tmpopt/numerics/batch/crossings.py). This is
   tmpopt.numerics.batch.kernel's MX kernel with its branches as index sets: each jump
   runs the same operations in the same order, whichever jumps share its block. */
#include <stdlib.h>

static long padded(long m) { return (m + W - 1) / W * W; }

static double* block(long rows, long columns) {
  long size = rows * columns;
  return malloc(sizeof(double) * (size > 0 ? size : 1));
}

/* Columns idx[0..m) of src (rows x src_n) into dst (rows x mp), the padding columns
   copies of the last (so that they compute on ordinary numbers). */
static void gather(double* dst, long mp, const double* src, long src_n, long rows,
                   const long* idx, long m) {
  for (long r = 0; r < rows; ++r) {
    for (long i = 0; i < m; ++i) dst[r * mp + i] = src[r * src_n + idx[i]];
    for (long i = m; i < mp; ++i) dst[r * mp + i] = dst[r * mp + m - 1];
  }
}

/* Columns 0..m) of src (rows x mp) into columns idx[0..m) of dst (rows x dst_n). */
static void scatter(double* dst, long dst_n, const double* src, long mp, long rows,
                    const long* idx, long m) {
  for (long r = 0; r < rows; ++r)
    for (long i = 0; i < m; ++i) dst[r * dst_n + idx[i]] = src[r * mp + i];
}

/* One row of P values into a block row of Pp, padded. */
static void pad_row(double* row, long P, long Pp) {
  for (long i = P; i < Pp; ++i) row[i] = row[P - 1];
}

/* The crossings (lane[p], entry[p]) of the event vector in the steps of the jumps of
   carry/k/step (stride mp), by Illinois passes on DOP853 trial steps (jump_illinois, all
   passes in one call): where each first passes zero, tau[p]. */
static void illinois(const double* carry, const double* k, const double* step, long mp,
                     const long* lane, const long* entry, long P, double* tau) {
  long Pp = padded(P);
  double *x = block(NX, Pp), *kk = block(NKC, Pp), *phase = block(1, Pp);
  double *which = block(1, Pp), *h = block(1, Pp), *state = block(6, Pp);
  double *out = block(6, Pp);
  gather(x, Pp, carry, mp, NX, lane, P);
  gather(kk, Pp, k, mp, NKC, lane, P);
  gather(phase, Pp, carry + PHASE * mp, mp, 1, lane, P);
  gather(h, Pp, step, mp, 1, lane, P);
  for (long p = 0; p < P; ++p) {
    long i = lane[p], e = entry[p];
    which[p] = (double)e;
    state[0 * Pp + p] = 0.0;
    state[1 * Pp + p] = h[p];
    state[2 * Pp + p] = carry[(G_AT + e) * mp + i];
    state[3 * Pp + p] = step[(2 + NX + e) * mp + i];
    state[4 * Pp + p] = 0.0;
    state[5 * Pp + p] = 0.0;
  }
  pad_row(which, P, Pp);
  for (long r = 0; r < 6; ++r) pad_row(state + r * Pp, P, Pp);
  {
    const double* arg[] = {state, x, phase, which, h, kk};
    double* res[] = {out};
    jump_illinois(arg, res, Pp);
  }
  for (long p = 0; p < P; ++p) tau[p] = out[1 * Pp + p];
  free(x); free(kk); free(phase); free(which); free(h); free(state); free(out);
}

/* The states x_at (NX x padded(P)) of P jumps, lane[p] of carry/k (stride mp), a time
   tau[p] into their steps: one DOP853 step each. */
static void states_at(const double* carry, const double* k, long mp, const long* lane,
                      const double* tau, long P, double* x_at) {
  long Pp = padded(P);
  double *x = block(NX, Pp), *kk = block(NKC, Pp), *phase = block(1, Pp);
  double *taus = block(1, Pp), *g = block(NG, Pp);
  gather(x, Pp, carry, mp, NX, lane, P);
  gather(kk, Pp, k, mp, NKC, lane, P);
  gather(phase, Pp, carry + PHASE * mp, mp, 1, lane, P);
  for (long p = 0; p < P; ++p) taus[p] = tau[p];
  pad_row(taus, P, Pp);
  {
    const double* arg[] = {x, phase, taus, kk};
    double* res[] = {x_at, g};
    jump_state_at(arg, res, Pp);
  }
  free(x); free(kk); free(phase); free(taus); free(g);
}

/* The carries (out) after the m steps of carry/k/step (stride mp) that crossed events:
   where each event crossed (on the step's continuous extension, jump_event_times; the
   lift-off by Illinois passes), the state there, and the step resolved (cut: the kink
   each step was cut at, -1 none). */
static void eventful(const double* carry, const double* k, const double* step,
                     const double* cut, long m, long mp, double* out) {
  double *crossed = block(NE, mp), *kinks = block(NK, mp);
  double *taus = block(NE, mp), *x_events = block(NX * NE, mp);
  {
    const double* arg[] = {carry, step};
    double* res[] = {crossed, kinks};
    jump_flags(arg, res, mp);
  }
  {
    const double* arg[] = {carry, carry + PHASE * mp, step, carry + G_AT * mp,
                           step + (2 + NX) * mp, crossed, k};
    double* res[] = {taus};
    jump_event_times(arg, res, mp);
  }
  for (long e = 0; e < NE; ++e)
    for (long i = 0; i < mp; ++i)
      for (long r = 0; r < NX; ++r) x_events[(e * NX + r) * mp + i] = carry[r * mp + i];
  long P = 0;
  for (long e = 0; e < NE; ++e)
    for (long i = 0; i < m; ++i) P += crossed[e * mp + i] != 0.0;
  if (P) {
    long *lane = malloc(sizeof(long) * P), *entry = malloc(sizeof(long) * P);
    double *tau = block(1, P), *x_at = block(NX, padded(P));
    long p = 0;
    for (long e = 0; e < NE; ++e)
      for (long i = 0; i < m; ++i)
        if (crossed[e * mp + i] != 0.0) {
          lane[p] = i; entry[p] = e; tau[p] = taus[e * mp + i]; ++p;
        }
    /* The lift-off (the ground reaction before it: not a polynomial along the step). */
    long L = 0, *lifting = malloc(sizeof(long) * P), *zero = malloc(sizeof(long) * P);
    double* lifted = block(1, P);
    for (p = 0; p < P; ++p)
      if (entry[p] == 0 && carry[PHASE * mp + lane[p]] == 0.0) { lifting[L] = p; ++L; }
    if (L) {
      long* which = malloc(sizeof(long) * L);
      for (long q = 0; q < L; ++q) { which[q] = lane[lifting[q]]; zero[q] = 0; }
      illinois(carry, k, step, mp, which, zero, L, lifted);
      for (long q = 0; q < L; ++q) {
        tau[lifting[q]] = lifted[q];
        taus[0 * mp + which[q]] = lifted[q];
      }
      free(which);
    }
    free(lifting); free(zero); free(lifted);
    states_at(carry, k, mp, lane, tau, P, x_at);
    for (p = 0; p < P; ++p)
      for (long r = 0; r < NX; ++r)
        x_events[(entry[p] * NX + r) * mp + lane[p]] = x_at[r * padded(P) + p];
    free(lane); free(entry); free(tau); free(x_at);
  }
  {
    const double* arg[] = {carry, k, step, taus, x_events, cut};
    double* res[] = {out};
    jump_resolve(arg, res, mp);
  }
  free(crossed); free(kinks); free(taus); free(x_events);
}

/* The carries (out) after the m steps of carry/k/step (stride mp) that crossed a kink:
   each cut at the first kink it crossed (located on the step's continuous extension,
   jump_kink_times), then its events resolved in the cut step. */
static void cut(const double* carry, const double* k, const double* step, long m, long mp,
                double* out) {
  double *crossed = block(NE, mp), *kinks = block(NK, mp), *taus = block(NK, mp);
  double *tau = block(1, mp), *first = block(1, mp), *cut_step = block(STEP, mp);
  {
    const double* arg[] = {carry, step};
    double* res[] = {crossed, kinks};
    jump_flags(arg, res, mp);
  }
  {
    const double* arg[] = {carry, carry + PHASE * mp, step, carry + (G_AT + NE) * mp,
                           step + (2 + NX + NE) * mp, kinks, k};
    double* res[] = {taus};
    jump_kink_times(arg, res, mp);
  }
  {
    const double* arg[] = {taus};
    double* res[] = {tau, first};
    jump_cut_point(arg, res, mp);
  }
  for (long i = 0; i < mp; ++i) {
    cut_step[0 * mp + i] = tau[i];
    cut_step[1 * mp + i] = step[0 * mp + i];  /* the step size reached (Python: h_next = h) */
  }
  {
    const double* arg[] = {carry, carry + PHASE * mp, tau, k};
    double* res[] = {cut_step + 2 * mp, cut_step + (2 + NX) * mp};
    jump_state_at(arg, res, mp);
  }
  eventful(carry, k, cut_step, first, m, mp, out);
  free(crossed); free(kinks); free(taus); free(tau); free(first); free(cut_step);
}

/* Keep the columns i of the block x (rows x mp) for which keep[i], in order, as a block
   of stride mq = padded(kept), padded with copies of its last column (in place: each
   value moves to a lower address, read before it is overwritten). */
static void compact(double* x, long rows, long mp, const int* keep, long m, long mq) {
  for (long r = 0; r < rows; ++r) {
    long q = 0;
    for (long i = 0; i < m; ++i)
      if (keep[i]) x[r * mq + q++] = x[r * mp + i];
    for (; q < mq; ++q) x[r * mq + q] = x[r * mq + q - 1];
  }
}

/* Every running jump of carry (NC x n, in place) advanced until it ends, or for at most
   rounds rounds; k: the constants (NKC x n). Returns the rounds taken.

   The running jumps' carries and constants stay gathered in one block between rounds
   (gathering and scattering them every round cost a twentieth of a Monte Carlo); a
   jump that ends is written back and the block compacted. */
long jump_run(double* carry, const double* k, long n, long rounds) {
  long np = padded(n);
  long *live = malloc(sizeof(long) * (n > 0 ? n : 1)), *chosen = malloc(sizeof(long) * np);
  int* keep = malloc(sizeof(int) * np);
  double *c = block(NC, np), *kk = block(NKC, np), *after = block(NC, np);
  double *way = block(1, np), *step = block(STEP, np);
  double *c2 = block(NC, np), *k2 = block(NKC, np), *s2 = block(STEP, np);
  double *out = block(NC, np), *none = block(1, np);
  for (long i = 0; i < np; ++i) none[i] = -1.0;
  long m = 0, round = 0;
  for (long j = 0; j < n; ++j)
    if (carry[STOP * n + j] == RUNNING) live[m++] = j;
  long mp = padded(m);
  if (m) {
    gather(c, mp, carry, n, NC, live, m);
    gather(kk, mp, k, n, NKC, live, m);
  }
  for (; round < rounds && m > 0; ++round) {
    {
      const double* arg[] = {c, kk};
      double* res[] = {after, way, step};
      jump_attempt(arg, res, mp);
    }
    /* A jump whose last attempt needs more comes back as it was before that attempt;
       its resolution replaces its column of the block. */
    for (int pass = 0; pass < 2; ++pass) {
      double code = pass == 0 ? EVENTFUL : CUT;
      long e = 0;
      for (long i = 0; i < m; ++i)
        if (way[i] == code) chosen[e++] = i;
      if (!e) continue;
      long ep = padded(e);
      gather(c2, ep, after, mp, NC, chosen, e);
      gather(k2, ep, kk, mp, NKC, chosen, e);
      gather(s2, ep, step, mp, STEP, chosen, e);
      if (pass == 0) eventful(c2, k2, s2, none, e, ep, out);
      else cut(c2, k2, s2, e, ep, out);
      scatter(after, mp, out, ep, NC, chosen, e);
    }
    double* swap = c; c = after; after = swap;
    /* The padding columns follow the last jump again (its resolution skipped them). */
    for (long r = 0; r < NC; ++r)
      for (long i = m; i < mp; ++i) c[r * mp + i] = c[r * mp + m - 1];
    long still = 0;
    for (long i = 0; i < m; ++i) still += keep[i] = c[STOP * mp + i] == RUNNING;
    if (still < m) {  /* write the ended jumps back, and close the block up */
      long ended = 0;
      for (long i = 0; i < m; ++i)
        if (!keep[i]) chosen[ended++] = i;
      for (long r = 0; r < NC; ++r)
        for (long q = 0; q < ended; ++q) carry[r * n + live[chosen[q]]] = c[r * mp + chosen[q]];
      long mq = padded(still);
      compact(c, NC, mp, keep, m, mq);
      compact(kk, NKC, mp, keep, m, mq);
      long q = 0;
      for (long i = 0; i < m; ++i)
        if (keep[i]) live[q++] = live[i];
      m = still;
      mp = mq;
    }
  }
  if (m) scatter(carry, n, c, mp, NC, live, m);  /* still running after the last round */
  free(live); free(chosen); free(keep); free(c); free(kk); free(after); free(way);
  free(step); free(c2); free(k2); free(s2); free(out); free(none);
  return round;
}
