within PDO;
package Examples "Closed loops of the paper's figures, an off-tip three-mode loop, an open-loop beam"
  annotation (Documentation(info="<html>
<p>Runnable models: <a href=\"modelica://PDO.Examples.PaperFig4\">PaperFig4</a> and
<a href=\"modelica://PDO.Examples.PaperFig5\">PaperFig5</a> (the paper's two cases),
<a href=\"modelica://PDO.Examples.OffTipThreeModes\">OffTipThreeModes</a> and
<a href=\"modelica://PDO.Examples.OpenLoopBeam\">OpenLoopBeam</a>. Each declares an
<code>experiment</code> with Interval = Ts, so that the results are reported at the
sampling instants.</p>
</html>"));
end Examples;
