// Fused training loop for the Jordan P-RNN: forward, exact BPTT and the weight update for a
// batch of independent networks, many epochs per call (fused.py builds and calls it).
//
// Networks are independent, so the loop runs network-outer, epoch-inner: one network's
// weights (~6 KB), optimiser state and activations (~70 KB) stay in L1/L2 for the whole
// chunk of epochs, and the batch splits over threads with no synchronisation at all.
// The arithmetic is model.py's (tests/grounding_lab/test_fused.py holds it to autograd).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <xmmintrin.h>
#include <pmmintrin.h>

namespace {

constexpr int N_IN = 56, N_OUT = 49, T = 12, J = 7;
constexpr int IN_JOINTS = 14, IN_STATE = 49, OUT_JOINTS = 26;

template <typename F> inline F logistic(F x) {
  // Saturated anyway beyond +-50; the clamp keeps exp finite under -ffast-math.
  x = std::min(std::max(x, F(-50)), F(50));
  return F(1) / (F(1) + std::exp(-x));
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

template <typename F> struct Workspace {
  std::vector<F> base, h, y, fed, da_static, g_in, g_out, dz;
  void size(int n, int H) {
    base.assign(size_t(n) * H, 0); h.assign(size_t(T) * n * H, 0); y.assign(size_t(T) * n * N_OUT, 0);
    fed.assign(size_t(T) * n * 2 * J, 0); da_static.assign(size_t(n) * H, 0);
    g_in.assign(size_t(N_IN + 1) * H, 0); g_out.assign(size_t(H + 1) * N_OUT, 0); dz.assign(N_OUT, 0);
  }
};

// One epoch's forward and, if wanted, gradient (into ws.g_in, ws.g_out) for network k.
// Returns through mse/motor the MSE over the trained outputs and over the motor outputs.
template <typename F>
void epoch(const Shared &s, const Arrays<F> &a, int k, Workspace<F> &ws, bool gradient, F &mse, F &motor) {
  const int H = s.hidden, n0 = s.seq_start[k], N = s.seq_count[k];
  const F *W_in = a.w_in + size_t(k) * (N_IN + 1) * H, *W_out = a.w_out + size_t(k) * (H + 1) * N_OUT;
  const F *w_joint = W_in + IN_JOINTS * H, *w_state = W_in + IN_STATE * H, *b_out = W_out + H * N_OUT;
  // Inputs that do not change over time (words, features, bias): once per sequence.
  for (int n = 0; n < N; ++n) {
    const F *x = a.statics + size_t(n0 + n) * (N_IN + 1);
    F *b = &ws.base[size_t(n) * H];
    std::fill(b, b + H, F(0));
    for (int i = 0; i <= N_IN; ++i) {
      if (x[i] == F(0)) continue;             // one-hot words: most inputs are 0
      const F xi = x[i], *w = W_in + size_t(i) * H;
#pragma omp simd
      for (int j = 0; j < H; ++j) b[j] += xi * w[j];
    }
  }
  double sq_all = 0, sq_motor = 0, n_err = 0, n_motor = 0;
  for (int n = 0; n < N; ++n) {
    const F *rows = a.joints + size_t(n0 + n) * (T + 1) * J;
    const F *target = a.targets + size_t(n0 + n) * N_OUT, *mask = a.mask + size_t(n0 + n) * N_OUT;
    for (int o = 0; o < N_OUT; ++o) n_err += mask[o];
    for (int o = OUT_JOINTS; o < OUT_JOINTS + J; ++o) n_motor += mask[o];
    F state[J], joints[J];
    for (int i = 0; i < J; ++i) { state[i] = F(0.5); joints[i] = rows[i]; }
    for (int t = 0; t < T; ++t) {
      F *fed = &ws.fed[(size_t(t) * N + n) * 2 * J], *h = &ws.h[(size_t(t) * N + n) * H];
      F *y = &ws.y[(size_t(t) * N + n) * N_OUT];
      for (int i = 0; i < J; ++i) { fed[i] = joints[i]; fed[J + i] = state[i]; }
      F z[64];
      const F *b = &ws.base[size_t(n) * H];
      for (int j = 0; j < H; ++j) z[j] = b[j];
      for (int i = 0; i < J; ++i) {
        const F xj = joints[i], xs = state[i], *wj = w_joint + size_t(i) * H, *ws_ = w_state + size_t(i) * H;
#pragma omp simd
        for (int j = 0; j < H; ++j) z[j] += xj * wj[j] + xs * ws_[j];
      }
#pragma omp simd
      for (int j = 0; j < H; ++j) h[j] = logistic(z[j]);
      F zo[N_OUT];
      for (int o = 0; o < N_OUT; ++o) zo[o] = b_out[o];
      for (int j = 0; j < H; ++j) {
        const F hj = h[j], *w = W_out + size_t(j) * N_OUT;
#pragma omp simd
        for (int o = 0; o < N_OUT; ++o) zo[o] += hj * w[o];
      }
#pragma omp simd
      for (int o = 0; o < N_OUT; ++o) y[o] = logistic(zo[o]);
      for (int o = 0; o < N_OUT; ++o) {
        const F d = (o >= OUT_JOINTS && o < OUT_JOINTS + J) ? rows[(t + 1) * J + o - OUT_JOINTS] : target[o];
        const F e = (y[o] - d) * mask[o];
        sq_all += double(e) * e;
        if (o >= OUT_JOINTS && o < OUT_JOINTS + J) sq_motor += double(e) * e;
      }
      for (int i = 0; i < J; ++i) {
        state[i] = y[OUT_JOINTS + i];
        joints[i] = s.closed_loop ? state[i] : rows[(t + 1) * J + i];
      }
    }
  }
  mse = F(sq_all / std::max(T * n_err, 1.0));
  motor = F(sq_motor / std::max(T * n_motor, 1.0));
  if (!gradient) return;

  // Backward through time. dE/dy = mask (y - d) [x motor_loss_weight on the motor outputs] / N.
  std::fill(ws.g_in.begin(), ws.g_in.end(), F(0));
  std::fill(ws.g_out.begin(), ws.g_out.end(), F(0));
  F *g_in = ws.g_in.data(), *g_out = ws.g_out.data(), *dz = ws.dz.data();
  for (int n = 0; n < N; ++n) {
    const F *rows = a.joints + size_t(n0 + n) * (T + 1) * J;
    const F *target = a.targets + size_t(n0 + n) * N_OUT, *mask = a.mask + size_t(n0 + n) * N_OUT;
    F *da_sum = &ws.da_static[size_t(n) * H];
    std::fill(da_sum, da_sum + H, F(0));
    F g_motor[J] = {0, 0, 0, 0, 0, 0, 0};     // dE/d(motor output at t), from step t+1
    for (int t = T - 1; t >= 0; --t) {
      const F *fed = &ws.fed[(size_t(t) * N + n) * 2 * J], *h = &ws.h[(size_t(t) * N + n) * H];
      const F *y = &ws.y[(size_t(t) * N + n) * N_OUT];
#pragma omp simd
      for (int o = 0; o < N_OUT; ++o) dz[o] = (y[o] - target[o]) * mask[o];
      for (int i = 0; i < J; ++i) {
        const int o = OUT_JOINTS + i;
        F e = (y[o] - rows[(t + 1) * J + i]) * mask[o];
        if (s.motor_weighted) e *= F(s.motor_loss_weight);
        dz[o] = e + g_motor[i];
      }
#pragma omp simd
      for (int o = 0; o < N_OUT; ++o) dz[o] *= y[o] * (F(1) - y[o]);
      F da[64];
      for (int j = 0; j < H; ++j) {
        const F hj = h[j], *w = W_out + size_t(j) * N_OUT;
        F *g = g_out + size_t(j) * N_OUT;
        F dh = 0;
#pragma omp simd reduction(+ : dh)
        for (int o = 0; o < N_OUT; ++o) { dh += w[o] * dz[o]; g[o] += hj * dz[o]; }
        da[j] = dh * hj * (F(1) - hj);
      }
#pragma omp simd
      for (int o = 0; o < N_OUT; ++o) g_out[size_t(H) * N_OUT + o] += dz[o];
#pragma omp simd
      for (int j = 0; j < H; ++j) da_sum[j] += da[j];
      for (int i = 0; i < J; ++i) {
        F *gj = g_in + size_t(IN_JOINTS + i) * H, *gs = g_in + size_t(IN_STATE + i) * H;
        const F xj = fed[i], xs = fed[J + i];
#pragma omp simd
        for (int j = 0; j < H; ++j) { gj[j] += xj * da[j]; gs[j] += xs * da[j]; }
      }
      // The motor output at t-1 fed this step's state units (and, in closed loop, its joints).
      for (int i = 0; i < J; ++i) {
        F g = 0;
        if (t > 0 && !s.classic) {
          const F *wj = w_joint + size_t(i) * H, *ws_ = w_state + size_t(i) * H;
          if (s.closed_loop) {
#pragma omp simd reduction(+ : g)
            for (int j = 0; j < H; ++j) g += da[j] * (ws_[j] + wj[j]);
          } else {
#pragma omp simd reduction(+ : g)
            for (int j = 0; j < H; ++j) g += da[j] * ws_[j];
          }
        }
        g_motor[i] = g;
      }
    }
    const F *x = a.statics + size_t(n0 + n) * (N_IN + 1);
    for (int i = 0; i <= N_IN; ++i) {
      if (x[i] == F(0)) continue;
      F *g = g_in + size_t(i) * H;
      const F xi = x[i];
#pragma omp simd
      for (int j = 0; j < H; ++j) g[j] += xi * da_sum[j];
    }
  }
  const F inv_n = F(1) / F(N);
  for (auto &g : ws.g_in) g *= inv_n;
  for (auto &g : ws.g_out) g *= inv_n;
}

template <typename F>
void update(const Shared &s, const Arrays<F> &a, int k, Workspace<F> &ws, int epoch_index) {
  const int H = s.hidden;
  const size_t n_in = size_t(N_IN + 1) * H, n_out = size_t(H + 1) * N_OUT;
  const F lr = F(s.learning_rate[k]), mom = F(s.momentum[k]);
  F *w[2] = {a.w_in + k * n_in, a.w_out + k * n_out}, *m[2] = {a.m_in + k * n_in, a.m_out + k * n_out};
  F *v[2] = {a.v_in + k * n_in, a.v_out + k * n_out};
  const F *g[2] = {ws.g_in.data(), ws.g_out.data()};
  const size_t len[2] = {n_in, n_out};
  if (!s.adam) {                                // v = momentum v - lr g; w += v
    for (int p = 0; p < 2; ++p)
#pragma omp simd
      for (size_t i = 0; i < len[p]; ++i) { m[p][i] = mom * m[p][i] - lr * g[p][i]; w[p][i] += m[p][i]; }
    return;
  }
  const F b1 = F(s.beta1), b2 = F(s.beta2), eps = F(s.eps);
  const F c1 = F(1) / F(1 - std::pow(s.beta1, epoch_index + 1)), c2 = F(1) / F(1 - std::pow(s.beta2, epoch_index + 1));
  for (int p = 0; p < 2; ++p)
#pragma omp simd
    for (size_t i = 0; i < len[p]; ++i) {
      m[p][i] = b1 * m[p][i] + (F(1) - b1) * g[p][i];
      v[p][i] = b2 * v[p][i] + (F(1) - b2) * g[p][i] * g[p][i];
      w[p][i] -= lr * (m[p][i] * c1) / (std::sqrt(v[p][i] * c2) + eps);
    }
}

// Algorithm 5.1 for epochs [epoch_begin, epoch_end) of every still-active network: the same
// order as trainer.train_stage (error, curve, stop test, then gradient and update).
template <typename F> void train(const Shared &s, const Arrays<F> &a, int threads) {
#pragma omp parallel num_threads(threads)
  {
    _mm_setcsr(_mm_getcsr() | 0x8040);        // flush denormals (saturated units make them, 100x slower)
    Workspace<F> ws;
#pragma omp for schedule(dynamic, 1)
    for (int k = 0; k < s.n_networks; ++k) {
      if (!a.active[k]) continue;
      ws.size(s.seq_count[k], s.hidden);
      for (int e = s.epoch_begin; e < s.epoch_end && a.active[k]; ++e) {
        F mse, motor;
        const bool last = e == s.max_epochs;
        epoch(s, a, k, ws, true, mse, motor);
        if (e == 0) a.mse_start[k] = mse;
        a.mse_end[k] = mse;
        a.motor_end[k] = motor;
        bool done = mse <= F(s.mse_threshold[k]);
        if (s.motor_threshold[k] >= 0) done = done && motor <= F(s.motor_threshold[k]);
        if (done) { a.converged[k] = 1; a.epochs[k] = e; }
        if (done || last) a.active[k] = 0;
        // The curve holds every network's MSE each curve_every epochs, frozen ones included.
        if (e % s.curve_every == 0) a.curve[size_t(e / s.curve_every) * s.n_networks + k] = mse;
        if (!a.active[k]) {                       // fill the rest of the curve with the frozen MSE
          for (int r = e / s.curve_every + 1; r < s.curve_rows; ++r) a.curve[size_t(r) * s.n_networks + k] = mse;
          break;
        }
        update(s, a, k, ws, e);
      }
    }
  }
}

}  // namespace

extern "C" {
int fused_abi_version() { return 1; }

#define ENTRY(NAME, F)                                                                                   \
  void NAME(const Shared *s, const F *statics, const F *joints, const F *targets, const F *mask, F *w_in, \
            F *w_out, F *m_in, F *m_out, F *v_in, F *v_out, uint8_t *active, uint8_t *converged,          \
            int32_t *epochs, F *mse_start, F *mse_end, F *motor_end, F *curve, int threads) {             \
    Arrays<F> a{statics, joints, targets, mask, w_in, w_out, m_in, m_out, v_in, v_out,                   \
                active, converged, epochs, mse_start, mse_end, motor_end, curve};                        \
    train<F>(*s, a, threads);                                                                            \
  }
ENTRY(fused_train_f32, float)
ENTRY(fused_train_f64, double)
}
