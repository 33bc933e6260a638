/* The dashboard's "Study this design" link: it hands the current scenario to the study page
 * through this tab's sessionStorage (static/study.js takes it as the study's base when its
 * address says #from=dashboard). A new tab opened from the link gets a copy of it. */
"use strict";

(() => {
  const link = document.getElementById("btn-study");
  const handOver = () => {
    const state = window.idsice && window.idsice.state();
    if (state && state.scenario) sessionStorage.setItem("idsice.study.base", JSON.stringify(state.scenario));
  };
  link.addEventListener("click", handOver);
  link.addEventListener("auxclick", handOver);
})();
