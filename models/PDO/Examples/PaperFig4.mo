within PDO.Examples;
model PaperFig4 "Closed loop of the paper's Fig. 4: gamma = 0.005, f1 = 0.19, tip sensing and actuation"
  parameter Real f1(unit = "1") = 0.19 "Sample ratio of mode 1";
  parameter Real gamma(unit = "1") = 0.005 "Damping";
  parameter Real Ts(unit = "1") = PDO.Functions.samplingPeriod(f1, gamma) "Sampling period";
  PDO.ModalBeam beam(M = 2, gamma = fill(gamma, 2), xi_s = 1, xi_a = 1, Ts = Ts, x0 = {0, 0})
    "Two-mode cantilever, starting at rest";
  PDO.PulseController controller(Ts = Ts, L = 0, sigma = 1, F0 = 1e-3, b_pre = 0)
    "Quantiser and delay line, loop sign +1";
equation
  connect(beam.y, controller.y);
  connect(controller.impulse, beam.impulse);
  annotation (
    experiment(StopTime = 1358.1346142988746, Interval = 0.33953365357471865),
    Documentation(info="<html>
<p>The case of the paper's Fig. 4 (&gamma; = 0.005, f<sub>1</sub> = 0.19, &xi;<sub>s</sub> =
&xi;<sub>a</sub> = 1, M = 2), with &sigma; = +1 and L = 0, from rest: the quantiser's
sgn(0) = +1 fires the first pulse. Mode 1 dominates, mode 2 is visible (A<sub>2</sub>/A<sub>1</sub>
&asymp; 0.036). StopTime = 4000 Ts.</p>
</html>"));
end PaperFig4;
