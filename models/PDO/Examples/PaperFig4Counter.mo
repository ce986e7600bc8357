within PDO.Examples;
model PaperFig4Counter "The closed loop of Fig. 4 with the frequency read-out of its bitstream"
  extends PDO.Examples.PaperFig4;
  PDO.FrequencyCounter counter(Ts = Ts, gate = 50, estimator = 0)
    "Sign-change counting over gates of 50 samples";
equation
  connect(controller.b, counter.b);
  annotation (
    experiment(StopTime = 1358.1346142988746, Interval = 0.33953365357471865),
    Documentation(info="<html>
<p>The case of <a href=\"modelica://PDO.Examples.PaperFig4\">PaperFig4</a> with the
<a href=\"modelica://PDO.FrequencyCounter\">FrequencyCounter</a> on the controller's bit:
f<sub>osc</sub> per gate of 50 samples, close to f<sub>1</sub> = 0.19 cycles per sample once
the oscillation has built up. StopTime = 4000 Ts.</p>
</html>"));
end PaperFig4Counter;
