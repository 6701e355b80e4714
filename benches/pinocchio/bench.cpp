// Pinocchio micro-benchmark: small biped (fixed base 8 DOF / free-flyer + 8).
// biped_dynamics' copy of the shared anchor, extended with the frame Jacobian, the centroidal
// map (ccrba), the centroidal momentum rate and one-contact inverse dynamics (RNEA + frame
// Jacobian + one 6x6 solve) on a frame named in the exported model (export_model.py FRAME).
// Model built exactly like the Python pin_model(p, floating) in the brief.
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <Eigen/LU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <random>
#include <string>
#include <vector>

using namespace pinocchio;

#ifndef VARIANT
#define VARIANT "unnamed"
#endif

struct Params {
  double P = 1.0, M = 2.0, L = 2.0, F = 0.5, m = 1.0, l = 1.0, f = 0.25;
  double m_pelvis = 1.0, m_thigh = 1.0, m_shank = 1.0, m_foot = 0.5;
};

static Model pin_model(const Params & p, bool floating) {
  Model mdl;
  JointIndex root = 0;
  const Eigen::Matrix3d Z = Eigen::Matrix3d::Zero(), I3 = Eigen::Matrix3d::Identity();
  if (floating) root = mdl.addJoint(0, JointModelFreeFlyer(), SE3::Identity(), "base");
  mdl.appendBodyToJoint(root, Inertia(p.m_pelvis, Eigen::Vector3d::Zero(), Z), SE3::Identity());
  const std::pair<double, std::string> sides[2] = {{+1.0, "r"}, {-1.0, "l"}};
  for (const auto & sp : sides) {
    const double side = sp.first; const std::string & pre = sp.second;
    JointIndex j1 = mdl.addJoint(root, JointModelRX(), SE3(I3, Eigen::Vector3d(side * p.P, 0, 0)), pre + "_hip_pitch");
    JointIndex j2 = mdl.addJoint(j1, JointModelRY(), SE3::Identity(), pre + "_hip_roll");
    mdl.appendBodyToJoint(j2, Inertia(p.m_thigh, Eigen::Vector3d(0, 0, -p.m), Z), SE3::Identity());
    JointIndex j3 = mdl.addJoint(j2, JointModelRX(), SE3(I3, Eigen::Vector3d(0, 0, -p.M)), pre + "_knee");
    mdl.appendBodyToJoint(j3, Inertia(p.m_shank, Eigen::Vector3d(0, 0, -p.l), Z), SE3::Identity());
    JointIndex j4 = mdl.addJoint(j3, JointModelRX(), SE3(I3, Eigen::Vector3d(0, 0, -p.L)), pre + "_ankle");
    mdl.appendBodyToJoint(j4, Inertia(p.m_foot, Eigen::Vector3d(0, p.f, 0), Z), SE3::Identity());
  }
  return mdl;
}

// A model exported by export_model.py from a URDF through Pinocchio's own URDF parser.
static std::string g_frame;  // the frame of the extended rows, if the model names one

static Model load_model(const std::string & path) {
  std::ifstream in(path);
  if (!in) { std::fprintf(stderr, "cannot open %s\n", path.c_str()); std::exit(2); }
  std::string word; long n = 0; in >> word >> n;
  Model mdl;
  g_frame.clear();
  for (long k = 0; k < n; ++k) {
    std::string name, kind; long parent; double ax[3], R[9], t[3], mass, c[3], I[6];
    in >> name >> parent >> kind;
    for (double & x : ax) in >> x;
    for (double & x : R) in >> x;
    for (double & x : t) in >> x;
    in >> mass; for (double & x : c) in >> x; for (double & x : I) in >> x;
    Eigen::Matrix3d Rm; Rm << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
    const SE3 place(Rm, Eigen::Vector3d(t[0], t[1], t[2]));
    const Eigen::Vector3d axis(ax[0], ax[1], ax[2]);
    JointIndex j;
    if (kind == "JointModelFreeFlyer") j = mdl.addJoint(parent, JointModelFreeFlyer(), place, name);
    else if (kind == "JointModelRX") j = mdl.addJoint(parent, JointModelRX(), place, name);
    else if (kind == "JointModelRY") j = mdl.addJoint(parent, JointModelRY(), place, name);
    else if (kind == "JointModelRZ") j = mdl.addJoint(parent, JointModelRZ(), place, name);
    else if (kind == "JointModelRevoluteUnaligned") j = mdl.addJoint(parent, JointModelRevoluteUnaligned(axis), place, name);
    else if (kind == "JointModelRUBX") j = mdl.addJoint(parent, JointModelRUBX(), place, name);
    else if (kind == "JointModelRUBY") j = mdl.addJoint(parent, JointModelRUBY(), place, name);
    else if (kind == "JointModelRUBZ") j = mdl.addJoint(parent, JointModelRUBZ(), place, name);
    else if (kind == "JointModelRevoluteUnboundedUnaligned") j = mdl.addJoint(parent, JointModelRevoluteUnboundedUnaligned(axis), place, name);
    else if (kind == "JointModelPX") j = mdl.addJoint(parent, JointModelPX(), place, name);
    else if (kind == "JointModelPY") j = mdl.addJoint(parent, JointModelPY(), place, name);
    else if (kind == "JointModelPZ") j = mdl.addJoint(parent, JointModelPZ(), place, name);
    else if (kind == "JointModelPrismaticUnaligned") j = mdl.addJoint(parent, JointModelPrismaticUnaligned(axis), place, name);
    else { std::fprintf(stderr, "%s: joint type %s not handled\n", path.c_str(), kind.c_str()); std::exit(2); }
    Eigen::Matrix3d Ic; Ic << I[0], I[1], I[3], I[1], I[2], I[4], I[3], I[4], I[5];
    mdl.appendBodyToJoint(j, Inertia(mass, Eigen::Vector3d(c[0], c[1], c[2]), Ic), SE3::Identity());
  }
  std::string tag;
  if (in >> tag && tag == "frame") {
    std::string name; long parent; double R[9], t[3];
    in >> name >> parent;
    for (double & x : R) in >> x;
    for (double & x : t) in >> x;
    Eigen::Matrix3d Rm; Rm << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
    mdl.addFrame(Frame(name, (JointIndex)parent, SE3(Rm, Eigen::Vector3d(t[0], t[1], t[2])), OP_FRAME));
    g_frame = name;
  }
  return mdl;
}

static constexpr int POOL = 1000;

struct Pool { Eigen::MatrixXd Q, V, A; };

static Pool make_pool(const Model & model, bool /*floating*/, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ang(-M_PI, M_PI), u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Pool P;
  P.Q.resize(model.nq, POOL); P.V.resize(model.nv, POOL); P.A.resize(model.nv, POOL);
  for (int k = 0; k < POOL; ++k) {
    for (JointIndex j = 1; j < (JointIndex)model.njoints; ++j) {
      const int iq = model.joints[j].idx_q(), nq = model.joints[j].nq();
      if (nq == 7) {  // free-flyer: position, unit quaternion (x,y,z,w)
        for (int i = 0; i < 3; ++i) P.Q(iq + i, k) = u(rng);
        Eigen::Vector4d qu(g(rng), g(rng), g(rng), g(rng)); qu.normalize();
        P.Q.block<4, 1>(iq + 3, k) = qu;
      } else if (nq == 2) {  // unbounded revolute: (cos, sin)
        const double a = ang(rng); P.Q(iq, k) = std::cos(a); P.Q(iq + 1, k) = std::sin(a);
      } else {
        P.Q(iq, k) = ang(rng);
      }
    }
    for (int i = 0; i < model.nv; ++i) { P.V(i, k) = u(rng); P.A(i, k) = u(rng); }
  }
  return P;
}

static volatile double g_sink;

template<class Fn>
static void bench(const char * model_name, const char * algo, Fn && fn, long N, int reps) {
  double acc = 0;
  int idx = 0;
  for (long k = 0; k < N / 5; ++k) { acc += fn(idx); if (++idx == POOL) idx = 0; }  // warm-up
  std::vector<double> ns(reps);
  for (int r = 0; r < reps; ++r) {
    idx = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < N; ++k) { acc += fn(idx); if (++idx == POOL) idx = 0; }
    auto t1 = std::chrono::steady_clock::now();
    ns[r] = std::chrono::duration<double, std::nano>(t1 - t0).count() / double(N);
  }
  g_sink = acc;
  std::vector<double> s = ns; std::sort(s.begin(), s.end());
  std::printf("RESULT %-12s %-9s %-18s median %8.1f  min %8.1f  ns/call  [", VARIANT, model_name, algo, s[reps / 2], s[0]);
  for (int r = 0; r < reps; ++r) std::printf("%s%.1f", r ? " " : "", ns[r]);
  std::printf("]\n");
  std::fflush(stdout);
}

static void dump_mat(FILE * f, const Eigen::MatrixXd & M) {
  std::fprintf(f, "%ld %ld\n", (long)M.rows(), (long)M.cols());
  for (long i = 0; i < M.rows(); ++i) { for (long j = 0; j < M.cols(); ++j) std::fprintf(f, "%.17g ", M(i, j)); std::fprintf(f, "\n"); }
}

int main(int argc, char ** argv) {
  long N = 1000000; int reps = 7; const char * dump = nullptr; std::string model_prefix;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--model") && i + 1 < argc) { model_prefix = argv[++i]; continue; }
    if (!std::strcmp(argv[i], "--N") && i + 1 < argc) N = std::atol(argv[++i]);
    else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc) dump = argv[++i];
  }
#ifdef PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  const char * ti = "yes (algorithms called from libpinocchio_default.so)";
#else
  const char * ti = "no (header-only, algorithms compiled into this binary)";
#endif
  std::printf("# variant=%s pinocchio=%s eigen=%d.%d.%d gcc=%s EIGEN_MAX_STATIC_ALIGN_BYTES=%d template_instantiation=%s sizeof(Data)=%zu\n",
              VARIANT, PINOCCHIO_VERSION, EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, __VERSION__,
              (int)EIGEN_MAX_STATIC_ALIGN_BYTES, ti, sizeof(Data));
  std::printf("# N=%ld calls per repeat, reps=%d, pool=%d random (q,v,a)\n", N, reps, POOL);

  Params p;
  for (int fl = 0; fl < 2; ++fl) {
    const bool floating = fl == 1;
    const char * mname = floating ? "floating" : "fixed";
    const Model model = model_prefix.empty() ? pin_model(p, floating) : load_model(model_prefix + "_" + mname + ".txt");
    Data data(model);
    Pool P = make_pool(model, floating, floating ? 12345u : 54321u);
    std::printf("# model %s: nq=%d nv=%d njoints=%d nbodies(inertias)=%zu\n", mname, model.nq, model.nv, model.njoints, model.inertias.size());

    if (dump) {  // pool + reference outputs of the first 3 configurations, for cross-checking against Python
      std::string fn = std::string(dump) + "/" + mname + "_" + VARIANT + ".txt";
      FILE * f = std::fopen(fn.c_str(), "w");
      dump_mat(f, P.Q); dump_mat(f, P.V); dump_mat(f, P.A);
      for (int k = 0; k < 3; ++k) {
        dump_mat(f, centerOfMass(model, data, P.Q.col(k), false));
        dump_mat(f, jacobianCenterOfMass(model, data, P.Q.col(k)));
        dump_mat(f, rnea(model, data, P.Q.col(k), P.V.col(k), P.A.col(k)));
        crba(model, data, P.Q.col(k));
        data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
        dump_mat(f, data.M);
        dump_mat(f, computeGeneralizedGravity(model, data, P.Q.col(k)));
      }
      std::fclose(f);
    }

    bench(mname, "fk", [&](int i) { forwardKinematics(model, data, P.Q.col(i)); return data.oMi[1].translation()[0]; }, N, reps);
    bench(mname, "com(q,false)", [&](int i) { return centerOfMass(model, data, P.Q.col(i), false)[0]; }, N, reps);
    bench(mname, "fk+com(POS,false)", [&](int i) {
      forwardKinematics(model, data, P.Q.col(i)); return centerOfMass(model, data, POSITION, false)[0]; }, N, reps);
    bench(mname, "jacCoM(q)", [&](int i) { return jacobianCenterOfMass(model, data, P.Q.col(i))(0, 0); }, N, reps);
    bench(mname, "rnea(q,v,a)", [&](int i) { return rnea(model, data, P.Q.col(i), P.V.col(i), P.A.col(i))[0]; }, N, reps);
    bench(mname, "crba(q)", [&](int i) { return crba(model, data, P.Q.col(i))(0, 0); }, N, reps);
    bench(mname, "gravity(q)", [&](int i) { return computeGeneralizedGravity(model, data, P.Q.col(i))[0]; }, N, reps);
    bench(mname, "ccrba(q,v)", [&](int i) { return ccrba(model, data, P.Q.col(i), P.V.col(i))(0, 0); }, N, reps);
    bench(mname, "dhg(q,v,a)", [&](int i) {
      return computeCentroidalMomentumTimeVariation(model, data, P.Q.col(i), P.V.col(i), P.A.col(i)).angular()[0]; }, N, reps);
    if (!g_frame.empty()) {
      const FrameIndex fid = model.getFrameId(g_frame);
      Data::Matrix6x J(6, model.nv);
      bench(mname, "frameJac(q)", [&](int i) {
        J.setZero(); computeFrameJacobian(model, data, P.Q.col(i), fid, LOCAL_WORLD_ALIGNED, J); return J(0, model.nv - 1); }, N, reps);
      if (floating) {
        Eigen::VectorXd tj(model.nv - 6);
        bench(mname, "contact1(q,v,a)", [&](int i) {
          const Eigen::VectorXd & tau = rnea(model, data, P.Q.col(i), P.V.col(i), P.A.col(i));
          J.setZero(); computeFrameJacobian(model, data, P.Q.col(i), fid, LOCAL, J);
          const Eigen::Matrix<double, 6, 1> f = J.leftCols<6>().transpose().partialPivLu().solve(tau.head<6>());
          tj.noalias() = tau.tail(model.nv - 6) - J.rightCols(model.nv - 6).transpose() * f;
          return tj[0]; }, N, reps);
      }
    }
  }
  return 0;
}
