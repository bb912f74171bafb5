// Fused training loop for the Jordan P-RNN: forward, exact BPTT and the weight update for a
// batch of independent networks, many epochs per call (fused.py builds and calls it).
//
// Networks are independent, so the loop runs network-outer, epoch-inner: one network's
// weights, optimiser state and activations (~100 KB) stay in L1/L2 for a whole chunk of
// epochs, and the batch splits over threads with no synchronisation. Inside, the layout is
// padded to compile-time sizes (hidden HP = 16/32/64, outputs 64, motor 8), so every small
// product is a few full vector operations; only what the time recursion needs (hidden units,
// motor outputs, the motor error fed back) is computed step by step, the rest as one product
// over all steps, as bptt.py does. The arithmetic is model.py's; tests/grounding_lab/
// test_fused.py holds it to the torch trainer and the autograd reference.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>
#include <xmmintrin.h>

namespace {

// The layout is the lexicon's (grounding_lab.data.Layout): fused.py compiles one library per
// layout with -D flags (fused.layout_flags), so the sizes stay compile-time constants.
#ifndef LAYOUT_N_IN   // built without -D flags: the paper's layout (14 | 7 | 12 | 16 | 7 in, 49 out)
#define LAYOUT_N_IN 56
#define LAYOUT_N_OUT 49
#define LAYOUT_STEPS 12
#define LAYOUT_JOINTS 7
#define LAYOUT_IN_JOINTS 14
#define LAYOUT_IN_STATE 49
#define LAYOUT_OUT_JOINTS 26
#define LAYOUT_OUT_PADDED 64
#define LAYOUT_JOINTS_PADDED 8
#endif
constexpr int N_IN = LAYOUT_N_IN, N_OUT = LAYOUT_N_OUT, T = LAYOUT_STEPS, J = LAYOUT_JOINTS;
constexpr int IN_JOINTS = LAYOUT_IN_JOINTS, IN_STATE = LAYOUT_IN_STATE, OUT_JOINTS = LAYOUT_OUT_JOINTS;
constexpr int OP = LAYOUT_OUT_PADDED, MP = LAYOUT_JOINTS_PADDED;     // padded outputs, padded motor outputs
static_assert(OP >= N_OUT && MP >= J, "padded sizes must hold the layout");

// The portable build (fused.py's default) gives the same bits on every x86-64 CPU: no
// -ffast-math and no FMA contraction (-ffp-contract=off), so every sum keeps its written
// order whatever vector width -march allows; no reduction the compiler may reorder
// (REDUCE below); and no libm call, because glibc picks exp's and pow's code by the CPU
// (an FMA variant where the CPU has FMA), which moves the last bit.
#ifdef FUSED_PORTABLE
#define REDUCE(...)
// exp(x) for |x| <= 50 in double: x = k ln2 + r with |r| <= ln2 / 2 (Cody-Waite, ln2 in two
// parts so k ln2 is exact), a degree-13 Taylor polynomial of e^r (error below 1e-16
// relative), then the exact scaling by 2^k. Only +, * and bit moves: the same bits everywhere.
inline double portable_exp(double x) {
  // Adding 1.5 * 2^52 rounds x log2(e) to the nearest integer k, which then sits in the low
  // mantissa bits of kd: 2^k is those bits moved up to the exponent. No int conversion, so
  // the loops that call this vectorise on any target.
  const double shifter = 6755399441055744.0;
  const double kd = x * 1.4426950408889634 + shifter, k = kd - shifter;
  const double r = (x - k * 6.93147180369123816490e-01) - k * 1.90821492927058770002e-10;
  // Horner's rule written out (a loop here would stop the callers' loops vectorising).
  constexpr double c2 = 1.0 / 2, c3 = 1.0 / 6, c4 = 1.0 / 24, c5 = 1.0 / 120, c6 = 1.0 / 720, c7 = 1.0 / 5040,
                   c8 = 1.0 / 40320, c9 = 1.0 / 362880, c10 = 1.0 / 3628800, c11 = 1.0 / 39916800,
                   c12 = 1.0 / 479001600, c13 = 1.0 / 6227020800;
  const double p = 1 + r * (1 + r * (c2 + r * (c3 + r * (c4 + r * (c5 + r * (c6 + r * (c7 + r * (c8 + r * (c9
                   + r * (c10 + r * (c11 + r * (c12 + r * c13))))))))))));
  uint64_t bits;
  std::memcpy(&bits, &kd, sizeof bits);
  bits = (bits + 1023) << 52;                         // |k| <= 73: a normal double
  double scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}
template <typename F> inline F exp_of(F x) { return F(portable_exp(double(x))); }
// beta^n by repeated squaring: the same bits everywhere, unlike libm's pow.
inline double power(double beta, int n) {
  double result = 1.0;
  for (; n > 0; n >>= 1, beta *= beta)
    if (n & 1) result *= beta;
  return result;
}
#else
#define PRAGMA(text) _Pragma(#text)
#define REDUCE(...) PRAGMA(omp simd reduction(+ : __VA_ARGS__))
template <typename F> inline F exp_of(F x) { return std::exp(x); }
inline double power(double beta, int n) { return std::pow(beta, n); }
#endif

template <typename F> inline F logistic(F x) {
  // Saturated anyway beyond +-50; the clamp keeps exp finite under -ffast-math.
  x = std::min(std::max(x, F(-50)), F(50));
  return F(1) / (F(1) + exp_of(-x));
}

struct Shared {          // read-only inputs, the same layout for float and double
  int n_networks, hidden;
  const int32_t *seq_start, *seq_count;    // per network: its sequences in the pattern arrays
  int closed_loop, classic, adam, motor_weighted;
  double motor_loss_weight, beta1, beta2, eps;
  const double *learning_rate, *momentum, *mse_threshold, *motor_threshold;  // per network
  int epoch_begin, epoch_end, max_epochs, curve_every, curve_rows;
};

template <typename F> struct Arrays {
  const F *statics, *joints, *targets, *mask;   // (Ntot,57), (Ntot,13,7), (Ntot,49), (Ntot,49)
  F *w_in, *w_out, *m_in, *m_out, *v_in, *v_out;  // (K,57,H), (K,H+1,49); m: momentum or Adam 1st, v: Adam 2nd
  uint8_t *active, *converged;
  int32_t *epochs;
  F *mse_start, *mse_end, *motor_end, *curve;   // (K,), curve (curve_rows, K)
};

template <typename F> using Buf = std::vector<F>;

// GCC vector types: a whole hidden layer (HP values) or output layer (OP) in registers, so the
// accumulations below are register chains, not stores and reloads of a small array.
template <typename F, int W> struct Vec { typedef F type __attribute__((vector_size(sizeof(F) * W))); };
template <typename V, typename F> inline V vload(const F *p) { V v; std::memcpy(&v, p, sizeof(V)); return v; }
template <typename V, typename F> inline void vstore(F *p, const V &v) { std::memcpy(p, &v, sizeof(V)); }

// One network's parameters in the padded layout: w_in (57, HP), w_out (HP + 1, OP), bias last.
template <typename F, int HP> struct Params {
  Buf<F> w_in = Buf<F>(size_t(N_IN + 1) * HP), w_out = Buf<F>(size_t(HP + 1) * OP);
  void zero() { std::fill(w_in.begin(), w_in.end(), F(0)); std::fill(w_out.begin(), w_out.end(), F(0)); }
  void load(const F *in, const F *out, int H) {
    zero();
    for (int i = 0; i <= N_IN; ++i) std::memcpy(&w_in[size_t(i) * HP], in + size_t(i) * H, sizeof(F) * H);
    for (int j = 0; j < H; ++j) std::memcpy(&w_out[size_t(j) * OP], out + size_t(j) * N_OUT, sizeof(F) * N_OUT);
    std::memcpy(&w_out[size_t(HP) * OP], out + size_t(H) * N_OUT, sizeof(F) * N_OUT);
  }
  void store(F *in, F *out, int H) const {
    for (int i = 0; i <= N_IN; ++i) std::memcpy(in + size_t(i) * H, &w_in[size_t(i) * HP], sizeof(F) * H);
    for (int j = 0; j < H; ++j) std::memcpy(out + size_t(j) * N_OUT, &w_out[size_t(j) * OP], sizeof(F) * N_OUT);
    std::memcpy(out + size_t(H) * N_OUT, &w_out[size_t(HP) * OP], sizeof(F) * N_OUT);
  }
};

template <typename F, int HP> struct Net {
  int N = 0, H = 0;
  Params<F, HP> w, g, m, v;
  // Per sequence and step (index t * N + n): what the backward pass reads.
  Buf<F> base, h, fed, y, dz, da, dh, target, mask, rows;
  Buf<F> w_out_t, w_motor, w_motor_t, w_feedback_t, b_motor;   // derived from w each epoch
  void size(int n, int hidden) {
    N = n; H = hidden;
    base.assign(size_t(N) * HP, 0); h.assign(size_t(T) * N * HP, 0); fed.assign(size_t(T) * N * 2 * MP, 0);
    y.assign(size_t(T) * N * OP, 0); dz.assign(size_t(T) * N * OP, 0); da.assign(size_t(T) * N * HP, 0);
    dh.assign(size_t(T) * N * HP, 0); target.assign(size_t(T) * N * OP, 0); mask.assign(size_t(N) * OP, 0);
    rows.assign(size_t(N) * (T + 1) * MP, 0);
    w_out_t.assign(size_t(OP) * HP, 0); w_motor.assign(size_t(HP) * MP, 0); w_motor_t.assign(size_t(MP) * HP, 0);
    w_feedback_t.assign(size_t(HP) * MP, 0); b_motor.assign(MP, 0);
  }
};

// The network's sequences in the padded layout, once per call: targets over time (the
// motor targets are the next joint row), masks, joint rows.
template <typename F, int HP>
void load_patterns(const Shared &s, const Arrays<F> &a, int k, Net<F, HP> &net) {
  const int n0 = s.seq_start[k], N = net.N;
  for (int n = 0; n < N; ++n) {
    const F *rows = a.joints + size_t(n0 + n) * (T + 1) * J;
    for (int r = 0; r <= T; ++r)
      for (int i = 0; i < J; ++i) net.rows[(size_t(n) * (T + 1) + r) * MP + i] = rows[r * J + i];
    for (int o = 0; o < N_OUT; ++o) net.mask[size_t(n) * OP + o] = a.mask[size_t(n0 + n) * N_OUT + o];
    for (int t = 0; t < T; ++t) {
      F *d = &net.target[(size_t(t) * N + n) * OP];
      for (int o = 0; o < N_OUT; ++o) d[o] = a.targets[size_t(n0 + n) * N_OUT + o];
      for (int i = 0; i < J; ++i) d[OUT_JOINTS + i] = rows[(t + 1) * J + i];
    }
  }
}

template <typename F, int HP>
void epoch(const Shared &s, const Arrays<F> &a, int k, Net<F, HP> &net, bool gradient, F &mse, F &motor) {
  const int N = net.N, TN = T * N, n0 = s.seq_start[k];
  const F *W_in = net.w.w_in.data(), *W_out = net.w.w_out.data(), *b_out = W_out + size_t(HP) * OP;
  const F *w_joint = W_in + size_t(IN_JOINTS) * HP, *w_state = W_in + size_t(IN_STATE) * HP;
  for (int j = 0; j < HP; ++j)
    for (int i = 0; i < MP; ++i) net.w_motor[size_t(j) * MP + i] = i < J ? W_out[size_t(j) * OP + OUT_JOINTS + i] : F(0);
  // Words, features and bias do not change over time: once per sequence (most inputs are 0).
  for (int n = 0; n < N; ++n) {
    const F *x = a.statics + size_t(n0 + n) * (N_IN + 1);
    F *b = &net.base[size_t(n) * HP];
    std::fill(b, b + HP, F(0));
    for (int i = 0; i <= N_IN; ++i) {
      if (x[i] == F(0)) continue;
      const F xi = x[i], *w = W_in + size_t(i) * HP;
#pragma omp simd
      for (int j = 0; j < HP; ++j) b[j] += xi * w[j];
    }
  }
  // The recursion: hidden units and motor outputs, step by step.
  using VH = typename Vec<F, HP>::type;
  using VM = typename Vec<F, MP>::type;
  for (int i = 0; i < MP; ++i) net.b_motor[i] = i < J ? b_out[OUT_JOINTS + i] : F(0);
  for (int n = 0; n < N; ++n) {
    const F *rows = &net.rows[size_t(n) * (T + 1) * MP];
    alignas(64) F state[MP], joints[MP];
    for (int i = 0; i < MP; ++i) { state[i] = i < J ? F(0.5) : F(0); joints[i] = rows[i]; }
    for (int t = 0; t < T; ++t) {
      const size_t tn = size_t(t) * N + n;
      F *fed = &net.fed[tn * 2 * MP], *h = &net.h[tn * HP], *y = &net.y[tn * OP];
      for (int i = 0; i < J; ++i) { fed[i] = joints[i]; fed[MP + i] = state[i]; }
      // Two independent sums (joints read, state units) halve the dependency chain.
      VH zj = vload<VH>(&net.base[size_t(n) * HP]), zs = {};
      for (int i = 0; i < J; ++i) {
        zj += joints[i] * vload<VH>(w_joint + size_t(i) * HP);
        zs += state[i] * vload<VH>(w_state + size_t(i) * HP);
      }
      alignas(64) F z[HP];
      vstore(z, zj + zs);
#pragma omp simd
      for (int j = 0; j < HP; ++j) h[j] = logistic(z[j]);
      VM m0 = vload<VM>(&net.b_motor[0]), m1 = {};
      for (int j = 0; j < HP; j += 2) {
        m0 += h[j] * vload<VM>(&net.w_motor[size_t(j) * MP]);
        m1 += h[j + 1] * vload<VM>(&net.w_motor[size_t(j + 1) * MP]);
      }
      alignas(64) F zm[MP];
      vstore(zm, m0 + m1);
      alignas(64) F ym[MP];
#pragma omp simd
      for (int i = 0; i < MP; ++i) ym[i] = logistic(zm[i]);
      for (int i = 0; i < J; ++i) {
        state[i] = ym[i];
        y[OUT_JOINTS + i] = state[i];
        joints[i] = s.closed_loop ? state[i] : rows[(t + 1) * MP + i];
      }
    }
  }
  // Every other output, for all steps at once (the motor outputs are the recursion's own).
  using VO = typename Vec<F, OP>::type;
  for (int tn = 0; tn < TN; ++tn) {
    const F *h = &net.h[size_t(tn) * HP];
    F *y = &net.y[size_t(tn) * OP];
    VO acc = vload<VO>(b_out);
    for (int j = 0; j < HP; ++j) acc += h[j] * vload<VO>(W_out + size_t(j) * OP);
    alignas(64) F zo[OP];
    vstore(zo, acc);
    alignas(64) F motor_out[MP];
    for (int i = 0; i < J; ++i) motor_out[i] = y[OUT_JOINTS + i];
#pragma omp simd
    for (int o = 0; o < OP; ++o) y[o] = logistic(zo[o]);
    for (int i = 0; i < J; ++i) y[OUT_JOINTS + i] = motor_out[i];
  }
  // Errors, and dz = dE/dz at each output's input (without the motor error fed back).
  double sq_all = 0, sq_motor = 0, n_err = 0, n_motor = 0;
  for (int n = 0; n < N; ++n) {
    for (int o = 0; o < N_OUT; ++o) n_err += net.mask[size_t(n) * OP + o];
    for (int i = 0; i < J; ++i) n_motor += net.mask[size_t(n) * OP + OUT_JOINTS + i];
  }
  const F motor_w = s.motor_weighted ? F(s.motor_loss_weight) : F(1);
  for (int t = 0; t < T; ++t)
    for (int n = 0; n < N; ++n) {
      const size_t tn = size_t(t) * N + n;
      const F *y = &net.y[tn * OP], *d = &net.target[tn * OP], *mk = &net.mask[size_t(n) * OP];
      F *dz = &net.dz[tn * OP];
      F sq = 0, sqm = 0;
      REDUCE(sq, sqm)
      for (int o = 0; o < OP; ++o) {
        const F e = (y[o] - d[o]) * mk[o];
        const bool is_motor = o >= OUT_JOINTS && o < OUT_JOINTS + J;
        sq += e * e;
        sqm += is_motor ? e * e : F(0);
        dz[o] = (is_motor ? e * motor_w : e) * y[o] * (F(1) - y[o]);
      }
      sq_all += sq;
      sq_motor += sqm;
    }
  mse = F(sq_all / std::max(T * n_err, 1.0));
  motor = F(sq_motor / std::max(T * n_motor, 1.0));
  if (!gradient) return;

  // Backward. dh = W_out dz for the local errors, for all steps at once.
  for (int j = 0; j < HP; ++j) {
    for (int o = 0; o < OP; ++o) net.w_out_t[size_t(o) * HP + j] = W_out[size_t(j) * OP + o];
    for (int i = 0; i < MP; ++i) {
      net.w_motor_t[size_t(i) * HP + j] = i < J ? W_out[size_t(j) * OP + OUT_JOINTS + i] : F(0);
      // What the motor output at t-1 feeds at t: the state units, and the joints in closed loop.
      net.w_feedback_t[size_t(j) * MP + i] =
          i < J ? w_state[size_t(i) * HP + j] + (s.closed_loop ? w_joint[size_t(i) * HP + j] : F(0)) : F(0);
    }
  }
  {
    int tn = 0;
    for (; tn + 4 <= TN; tn += 4) {          // four independent chains
      const F *d0 = &net.dz[size_t(tn) * OP], *d1 = d0 + OP, *d2 = d1 + OP, *d3 = d2 + OP;
      VH a0 = {}, a1 = {}, a2 = {}, a3 = {};
      for (int o = 0; o < N_OUT; ++o) {
        const VH w = vload<VH>(&net.w_out_t[size_t(o) * HP]);
        a0 += d0[o] * w; a1 += d1[o] * w; a2 += d2[o] * w; a3 += d3[o] * w;
      }
      F *out = &net.dh[size_t(tn) * HP];
      vstore(out, a0); vstore(out + HP, a1); vstore(out + 2 * HP, a2); vstore(out + 3 * HP, a3);
    }
    for (; tn < TN; ++tn) {
      const F *d0 = &net.dz[size_t(tn) * OP];
      VH a0 = {};
      for (int o = 0; o < N_OUT; ++o) a0 += d0[o] * vload<VH>(&net.w_out_t[size_t(o) * HP]);
      vstore(&net.dh[size_t(tn) * HP], a0);
    }
  }
  // Through time: the motor output at t got error back from step t+1.
  for (int n = 0; n < N; ++n) {
    alignas(64) F g_motor[MP] = {};
    for (int t = T - 1; t >= 0; --t) {
      const size_t tn = size_t(t) * N + n;
      const F *y = &net.y[tn * OP], *h = &net.h[tn * HP];
      F *dz = &net.dz[tn * OP], *da = &net.da[tn * HP];
      VH dh = vload<VH>(&net.dh[tn * HP]);
      for (int i = 0; i < J; ++i) {
        const F ym = y[OUT_JOINTS + i], dzf = g_motor[i] * ym * (F(1) - ym);
        dz[OUT_JOINTS + i] += dzf;
        dh += dzf * vload<VH>(&net.w_motor_t[size_t(i) * HP]);
      }
      const VH hv = vload<VH>(h);
      vstore(da, dh * hv * (F(1) - hv));
      VM g0 = {}, g1 = {};
      if (t > 0 && !s.classic)
        for (int j = 0; j < HP; j += 2) {
          g0 += da[j] * vload<VM>(&net.w_feedback_t[size_t(j) * MP]);
          g1 += da[j + 1] * vload<VM>(&net.w_feedback_t[size_t(j + 1) * MP]);
        }
      vstore(g_motor, g0 + g1);
    }
  }
  // The weight gradients: sums over all steps and sequences of input x error.
  net.g.zero();
  F *g_in = net.g.w_in.data(), *g_out = net.g.w_out.data();
  // g_out = sum over steps of h^T dz, four hidden rows at a time (16 accumulators in registers).
  for (int j0 = 0; j0 < HP; j0 += 4) {
    VO a0 = {}, a1 = {}, a2 = {}, a3 = {}, ab = {};
    for (int tn = 0; tn < TN; ++tn) {
      const F *h = &net.h[size_t(tn) * HP + j0];
      const VO d = vload<VO>(&net.dz[size_t(tn) * OP]);
      a0 += h[0] * d; a1 += h[1] * d; a2 += h[2] * d; a3 += h[3] * d;
      if (j0 == 0) ab += d;
    }
    vstore(g_out + size_t(j0) * OP, a0); vstore(g_out + size_t(j0 + 1) * OP, a1);
    vstore(g_out + size_t(j0 + 2) * OP, a2); vstore(g_out + size_t(j0 + 3) * OP, a3);
    if (j0 == 0) vstore(g_out + size_t(HP) * OP, ab);
  }
  // The fed-back inputs' rows: sum over steps of (joints read, state) x da.
  {
    VH gj[J] = {}, gs[J] = {};
    for (int tn = 0; tn < TN; ++tn) {
      const F *fed = &net.fed[size_t(tn) * 2 * MP];
      const VH da = vload<VH>(&net.da[size_t(tn) * HP]);
      for (int i = 0; i < J; ++i) { gj[i] += fed[i] * da; gs[i] += fed[MP + i] * da; }
    }
    for (int i = 0; i < J; ++i) {
      vstore(g_in + size_t(IN_JOINTS + i) * HP, vload<VH>(g_in + size_t(IN_JOINTS + i) * HP) + gj[i]);
      vstore(g_in + size_t(IN_STATE + i) * HP, vload<VH>(g_in + size_t(IN_STATE + i) * HP) + gs[i]);
    }
  }
  for (int n = 0; n < N; ++n) {
    alignas(64) F da_sum[HP] = {};
    for (int t = 0; t < T; ++t) {
      const F *da = &net.da[(size_t(t) * N + n) * HP];
#pragma omp simd
      for (int j = 0; j < HP; ++j) da_sum[j] += da[j];
    }
    const F *x = a.statics + size_t(n0 + n) * (N_IN + 1);
    for (int i = 0; i <= N_IN; ++i) {
      if (x[i] == F(0)) continue;
      F *g = g_in + size_t(i) * HP;
      const F xi = x[i];
#pragma omp simd
      for (int j = 0; j < HP; ++j) g[j] += xi * da_sum[j];
    }
  }
  // Padded hidden units (h = 0.5, no weights out) and padded outputs carry no gradient.
  const F inv_n = F(1) / F(N);
  for (int j = 0; j <= HP; ++j)
    for (int o = 0; o < OP; ++o) {
      F &g = g_out[size_t(j) * OP + o];
      g = ((j < net.H || j == HP) && o < N_OUT) ? g * inv_n : F(0);
    }
  for (int i = 0; i <= N_IN; ++i)
    for (int j = 0; j < HP; ++j) {
      F &g = g_in[size_t(i) * HP + j];
      g = j < net.H ? g * inv_n : F(0);
    }
}

template <typename F, int HP>
void update(const Shared &s, int k, Net<F, HP> &net, int epoch_index) {
  const F lr = F(s.learning_rate[k]), mom = F(s.momentum[k]);
  Buf<F> *w[2] = {&net.w.w_in, &net.w.w_out}, *g[2] = {&net.g.w_in, &net.g.w_out};
  Buf<F> *m[2] = {&net.m.w_in, &net.m.w_out}, *v[2] = {&net.v.w_in, &net.v.w_out};
  for (int p = 0; p < 2; ++p) {
    F *wp = w[p]->data(), *mp = m[p]->data(), *vp = v[p]->data();
    const F *gp = g[p]->data();
    const size_t len = w[p]->size();
    if (!s.adam) {                              // v = momentum v - lr g; w += v
#pragma omp simd
      for (size_t i = 0; i < len; ++i) { mp[i] = mom * mp[i] - lr * gp[i]; wp[i] += mp[i]; }
      continue;
    }
    const F b1 = F(s.beta1), b2 = F(s.beta2), eps = F(s.eps);
    const F c1 = F(1) / F(1 - power(s.beta1, epoch_index + 1)), c2 = F(1) / F(1 - power(s.beta2, epoch_index + 1));
#pragma omp simd
    for (size_t i = 0; i < len; ++i) {
      mp[i] = b1 * mp[i] + (F(1) - b1) * gp[i];
      vp[i] = b2 * vp[i] + (F(1) - b2) * gp[i] * gp[i];
      wp[i] -= lr * (mp[i] * c1) / (std::sqrt(vp[i] * c2) + eps);
    }
  }
}

// Algorithm 5.1 for epochs [epoch_begin, epoch_end) of every still-active network: the same
// order as trainer.train_stage (error, curve, stop test, then gradient and update).
template <typename F, int HP> void train(const Shared &s, const Arrays<F> &a, int threads) {
#pragma omp parallel num_threads(threads)
  {
    _mm_setcsr(_mm_getcsr() | 0x8040);        // flush denormals (saturated units make them, 100x slower)
    Net<F, HP> net;
    const int H = s.hidden;
    const size_t n_in = size_t(N_IN + 1) * H, n_out = size_t(H + 1) * N_OUT;
#pragma omp for schedule(dynamic, 1)
    for (int k = 0; k < s.n_networks; ++k) {
      if (!a.active[k]) continue;
      net.size(s.seq_count[k], H);
      load_patterns(s, a, k, net);
      net.w.load(a.w_in + k * n_in, a.w_out + k * n_out, H);
      net.m.load(a.m_in + k * n_in, a.m_out + k * n_out, H);
      net.v.load(a.v_in + k * n_in, a.v_out + k * n_out, H);
      for (int e = s.epoch_begin; e < s.epoch_end && a.active[k]; ++e) {
        F mse, motor;
        epoch(s, a, k, net, true, mse, motor);
        if (e == 0) a.mse_start[k] = mse;
        a.mse_end[k] = mse;
        a.motor_end[k] = motor;
        bool done = mse <= F(s.mse_threshold[k]);
        if (s.motor_threshold[k] >= 0) done = done && motor <= F(s.motor_threshold[k]);
        if (done) { a.converged[k] = 1; a.epochs[k] = e; }
        if (done || e == s.max_epochs) a.active[k] = 0;
        // The curve holds every network's MSE each curve_every epochs, frozen ones included.
        if (e % s.curve_every == 0) a.curve[size_t(e / s.curve_every) * s.n_networks + k] = mse;
        if (!a.active[k]) {
          for (int r = e / s.curve_every + 1; r < s.curve_rows; ++r) a.curve[size_t(r) * s.n_networks + k] = mse;
          break;
        }
        update(s, k, net, e);
      }
      net.w.store(a.w_in + k * n_in, a.w_out + k * n_out, H);
      net.m.store(a.m_in + k * n_in, a.m_out + k * n_out, H);
      net.v.store(a.v_in + k * n_in, a.v_out + k * n_out, H);
    }
  }
}

template <typename F> void train_any(const Shared &s, const Arrays<F> &a, int threads) {
  if (s.hidden <= 16) train<F, 16>(s, a, threads);
  else if (s.hidden <= 32) train<F, 32>(s, a, threads);
  else train<F, 64>(s, a, threads);
}

}  // namespace

extern "C" {
int fused_abi_version() { return 2; }
int fused_max_hidden() { return 64; }
int fused_layout_n_in() { return N_IN; }     // fused.py checks the build against the layout
int fused_layout_n_out() { return N_OUT; }

#define ENTRY(NAME, F)                                                                                   \
  void NAME(const Shared *s, const F *statics, const F *joints, const F *targets, const F *mask, F *w_in, \
            F *w_out, F *m_in, F *m_out, F *v_in, F *v_out, uint8_t *active, uint8_t *converged,          \
            int32_t *epochs, F *mse_start, F *mse_end, F *motor_end, F *curve, int threads) {             \
    Arrays<F> a{statics, joints, targets, mask, w_in, w_out, m_in, m_out, v_in, v_out,                   \
                active, converged, epochs, mse_start, mse_end, motor_end, curve};                        \
    train_any<F>(*s, a, threads);                                                                        \
  }
ENTRY(fused_train_f32, float)
ENTRY(fused_train_f64, double)
}
