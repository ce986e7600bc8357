within PDO.Interfaces;
connector IntegerInput = input Integer "Connector with one input signal of type Integer"
  annotation (Documentation(info="<html><p>A causal Integer input.</p></html>"));
