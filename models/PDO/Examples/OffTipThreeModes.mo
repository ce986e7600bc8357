within PDO.Examples;
model OffTipThreeModes "Closed loop with three modes, sensing at xi = 0.7 and actuation at xi = 0.45"
  parameter Real f1(unit = "1") = 0.11 "Sample ratio of mode 1";
  parameter Real gamma(unit = "1") = 0.005 "Damping";
  parameter Real Ts(unit = "1") = PDO.Functions.samplingPeriod(f1, gamma) "Sampling period";
  PDO.ModalBeam beam(M = 3, gamma = fill(gamma, 3), xi_s = 0.7, xi_a = 0.45, Ts = Ts,
    x0 = {1e-3, -2e-4, 1e-4}) "Three-mode cantilever";
  PDO.PulseController controller(Ts = Ts, L = 1, sigma = -1, F0 = 1e-3, b_pre = 1)
    "Two samples of loop delay, loop sign -1, pre-history +1";
equation
  connect(beam.y, controller.y);
  connect(controller.impulse, beam.impulse);
  annotation (
    experiment(StopTime = 786.2829346213536, Interval = 0.19657073365533839),
    Documentation(info="<html>
<p>M = 3 modes, off-tip sensing (&xi;<sub>s</sub> = 0.7) and actuation (&xi;<sub>a</sub> =
0.45), L = 1, &sigma; = &minus;1, b_pre = +1: a case where every part of the loop matters
(all three projections differ from the tip values, the pre-history drives the first
pulse). StopTime = 4000 Ts.</p>
</html>"));
end OffTipThreeModes;
