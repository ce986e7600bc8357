within PDO.Examples;
model PaperFig5 "Closed loop of the paper's Fig. 5: gamma = 0.005, f1 = 0.024, tip sensing and actuation"
  parameter Real f1(unit = "1") = 0.024 "Sample ratio of mode 1";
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
    experiment(StopTime = 5146.8212405624615, Interval = 0.042889512357385155),
    Documentation(info="<html>
<p>The case of the paper's Fig. 5 (&gamma; = 0.005, f<sub>1</sub> = 0.024), with
&sigma; = +1 and L = 0, from rest: mode 2 takes over (A<sub>2</sub>/A<sub>1</sub> &gt; 100 after
about 10<sup>5</sup> samples). The case is bistable: from x<sub>0</sub> = (10<sup>&minus;3</sup>, 0)
mode 1 wins instead. StopTime = 120000 Ts.</p>
</html>"));
end PaperFig5;
